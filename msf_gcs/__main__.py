"""``python -m msf_gcs``: the same as the ``msf-gcs`` command."""

import sys

from msf_gcs.cli import main

sys.exit(main())
