"""The ``msf-gcs`` command line: one module per sub-command, each with ``register(subparsers)``.

Exit codes: 0 success, 2 invalid input (one line on stderr naming the field), 3 no path, 1 other failures.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from msf_gcs.cli import (
    avoid_bench_cmd,
    bench_cmd,
    compare_cmd,
    demo_cmd,
    export_cmd,
    fly_cmd,
    keys_cmd,
    mission_cmd,
    plan_cmd,
    plot_cmd,
    scenarios_cmd,
    serve_cmd,
    sim_cmd,
    validate_cmd,
)

__all__ = ["main"]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_INVALID = 2
EXIT_NO_PATH = 3

_COMMANDS = (
    plan_cmd,
    validate_cmd,
    plot_cmd,
    sim_cmd,
    mission_cmd,
    export_cmd,
    demo_cmd,
    bench_cmd,
    scenarios_cmd,
    fly_cmd,
    avoid_bench_cmd,
    serve_cmd,
    keys_cmd,
    compare_cmd,
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_INVALID)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="msf-gcs", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (repeat for debug)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in _COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2), format="%(levelname)s %(name)s: %(message)s")
    try:
        code: int = args.handler(args)
    except KeyboardInterrupt:
        return 130
    return code
