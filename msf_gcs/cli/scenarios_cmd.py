"""``msf-gcs scenarios``: make scenario files. Each sub-command lives in its own module with
``register(subparsers)``; this module is only the group and the list of those modules."""

from __future__ import annotations

from typing import Any

from msf_gcs.cli import scenarios_random

__all__ = ["register"]

SUBCOMMANDS = (scenarios_random,)


def register(sub: Any) -> None:
    parser = sub.add_parser("scenarios", help="make scenario files (msf-scenario/1)")
    inner = parser.add_subparsers(dest="scenarios_command", required=True, parser_class=type(parser))
    for module in SUBCOMMANDS:
        module.register(inner)
