"""Helpers shared by the sub-commands: reading inputs and reporting user errors in one line."""

from __future__ import annotations

import sys

from planners import Scenario, load_scenario

__all__ = ["fail", "read_scenario"]


def fail(message: str) -> None:
    """Write one ``msf-gcs: error: ...`` line on stderr (never a traceback)."""
    sys.stderr.write(f"msf-gcs: error: {message}\n")


def read_scenario(path: str) -> Scenario | None:
    """Load a scenario, or report the invalid field on stderr and return ``None``."""
    try:
        return load_scenario(path)
    except ValueError as error:
        fail(str(error))
        return None
