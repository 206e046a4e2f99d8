"""``python -m msf_gcs``: the same as the ``msf-gcs`` command."""

import sys

from msf_gcs.cli import main

if __name__ == "__main__":  # not in a spawned worker process (the avoider's re-plan worker imports this module)
    sys.exit(main())
