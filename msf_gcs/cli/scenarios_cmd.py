"""``msf-gcs scenarios``: benchmark scenario suites. Each sub-command is its own module with ``register(sub)``."""

from __future__ import annotations

from typing import Any

from msf_gcs.cli import scenarios_generate, scenarios_plot

__all__ = ["register"]

_SUBCOMMANDS = (scenarios_generate, scenarios_plot)


def register(sub: Any) -> None:
    parser = sub.add_parser("scenarios", help="benchmark scenario suites: generate, plot")
    group = parser.add_subparsers(dest="scenarios_command", required=True, parser_class=type(parser))
    for module in _SUBCOMMANDS:
        module.register(group)
