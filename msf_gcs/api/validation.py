"""The one definition of a valid scenario at the HTTP edge: ``planners.load_scenario`` decides, and its
``ValueError`` (which starts with the field path) becomes a 422 with that field's JSON pointer. The service adds
resource limits of its own (obstacle count, grid size), answered as a separate problem type."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from msf_gcs.api.body import field_pointer
from msf_gcs.api.problems import ApiProblem
from planners import Scenario, load_scenario, scenario_to_dict

__all__ = ["MAX_GRID_CELLS", "MAX_OBSTACLES", "check_scenario", "scenario_verdict"]

MAX_OBSTACLES = 10_000
MAX_DYNAMIC_OBSTACLES = 64
MAX_GRID_CELLS = 2_000_000


def scenario_verdict(document: Any) -> tuple[Scenario | None, str | None, str | None]:
    """(scenario, None, None) when valid, else (None, field path, message) as ``load_scenario`` says."""
    if not isinstance(document, dict):
        return None, "scenario", f"scenario: must be an object, got {type(document).__name__}"
    try:
        return load_scenario(document), None, None
    except ValueError as error:
        text = str(error)
        field, _, _ = text.partition(": ")
        return None, field, text


def _limits(scenario: Scenario, prefix: Sequence[str | int]) -> None:
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    cells = math.prod(max(1.0, (h - lo) / scenario.resolution_m) for lo, h in zip(low, high, strict=True))
    checks = (
        (len(scenario.obstacles) > MAX_OBSTACLES, "obstacles", f"at most {MAX_OBSTACLES} obstacles"),
        (
            len(scenario.dynamic_obstacles) > MAX_DYNAMIC_OBSTACLES,
            "dynamic_obstacles",
            f"at most {MAX_DYNAMIC_OBSTACLES} dynamic obstacles",
        ),
        (cells > MAX_GRID_CELLS, "resolution_m", f"the grid would have {cells:.3g} cells, at most {MAX_GRID_CELLS}"),
    )
    for failed, field, detail in checks:
        if failed:
            where = field_pointer(field, prefix)
            raise ApiProblem(
                422, "scenario-too-large", f"{where}: {detail}", errors=[{"pointer": where, "detail": detail}]
            )


def check_scenario(document: Any, prefix: Sequence[str | int] = ()) -> tuple[Scenario, dict[str, Any]]:
    """The validated scenario and its normalised document, or a 422 naming the field."""
    scenario, field, message = scenario_verdict(document)
    if scenario is None:
        where = field_pointer(field or "scenario", prefix)
        detail = (message or "invalid").partition(": ")[2] or message or "invalid"
        raise ApiProblem(
            422, "invalid-scenario", f"{where or '/'}: {detail}", errors=[{"pointer": where, "detail": detail}]
        )
    _limits(scenario, prefix)
    return scenario, scenario_to_dict(scenario)
