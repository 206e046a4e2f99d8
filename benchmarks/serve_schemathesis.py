"""schemathesis over the whole OpenAPI of the service, >= 5000 requests (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.serve_schemathesis              # -n 260 per operation and phase
    nice -n 10 .venv/bin/python -m benchmarks.serve_schemathesis --max-examples 50

The checks and the exclusions (and why) are in ``tests/msf_gcs/api/fuzz.py``; the server-error check is
``tests/msf_gcs/api/st_hooks.py``. Prints the request count and the failures; exit 1 on any failure.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from tests.msf_gcs.api.fuzz import run_schemathesis


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--max-examples", type=int, default=260)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--log", type=Path, default=None, help="write schemathesis's whole output here")
    args = parser.parse_args()
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        result = run_schemathesis(
            Path(folder),
            max_examples=args.max_examples,
            hooks="tests.msf_gcs.api.st_hooks",
            seed=args.seed,
            timeout_s=3600,
        )
    if args.log is not None:
        args.log.write_text(result.output)
    summary = result.output[result.output.rfind("SUMMARY") :] if "SUMMARY" in result.output else result.output[-3000:]
    print(summary)
    print(
        f"{result.generated} requests generated, {result.failures} unique failures, exit {result.exit_code}, "
        f"{time.monotonic() - started:.0f} s"
    )
    return 0 if result.exit_code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
