"""The one definition of a valid scenario at the HTTP edge: ``planners.load_scenario`` decides, and its
``ValueError`` (which starts with the field path) becomes a 422 with that field's JSON pointer. The service adds
resource limits of its own (obstacle count, and the planning lattice's size with ``planners.admission.admit``, the
check ``planners.plan`` makes, under the service's ``max_lattice_nodes``), answered as a separate problem type."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from msf_gcs.api.body import field_pointer
from msf_gcs.api.problems import ApiProblem
from planners import Scenario, load_scenario, scenario_to_dict
from planners.admission import LatticeLimits, admit

__all__ = ["MAX_GRID_CELLS", "MAX_OBSTACLES", "check_scenario", "scenario_verdict"]

MAX_OBSTACLES = 10_000
MAX_DYNAMIC_OBSTACLES = 64
MAX_GRID_CELLS = 2_000_000  # the default of Settings.max_lattice_nodes
DEFAULT_LIMITS = LatticeLimits(max_nodes=MAX_GRID_CELLS, max_bytes=1024**3)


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


def _too_large(field: str, detail: str, prefix: Sequence[str | int]) -> ApiProblem:
    where = field_pointer(field, prefix)
    return ApiProblem(422, "scenario-too-large", f"{where}: {detail}", errors=[{"pointer": where, "detail": detail}])


def _limits(scenario: Scenario, prefix: Sequence[str | int], limits: LatticeLimits) -> None:
    if len(scenario.obstacles) > MAX_OBSTACLES:
        raise _too_large("obstacles", f"at most {MAX_OBSTACLES} obstacles", prefix)
    if len(scenario.dynamic_obstacles) > MAX_DYNAMIC_OBSTACLES:
        raise _too_large("dynamic_obstacles", f"at most {MAX_DYNAMIC_OBSTACLES} dynamic obstacles", prefix)
    try:
        admit(scenario, limits)
    except ValueError as error:
        field, _, detail = str(error).partition(": ")
        raise _too_large(field, detail, prefix) from None


def check_scenario(
    document: Any, prefix: Sequence[str | int] = (), *, limits: LatticeLimits = DEFAULT_LIMITS
) -> tuple[Scenario, dict[str, Any]]:
    """The validated scenario and its normalised document, or a 422 naming the field."""
    scenario, field, message = scenario_verdict(document)
    if scenario is None:
        where = field_pointer(field or "scenario", prefix)
        detail = (message or "invalid").partition(": ")[2] or message or "invalid"
        raise ApiProblem(
            422, "invalid-scenario", f"{where or '/'}: {detail}", errors=[{"pointer": where, "detail": detail}]
        )
    _limits(scenario, prefix, limits)
    return scenario, scenario_to_dict(scenario)
