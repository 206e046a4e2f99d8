"""The ``msf-plan/1`` document: ``plan_to_json`` (the service's encoding, the scenario's text encoded once) gives
the same bytes as compact ``json.dumps`` of ``plan_to_dict``, for plans that succeed and plans that fail."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from msf_gcs.plan_file import ScenarioText, plan_to_dict, plan_to_json
from planners import PlanStatus, load_scenario, plan

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
WALLED = {  # the goal is walled in: no path
    "format": "msf-scenario/1", "name": "walled", "bounds": {"min": [0, 0, 0], "max": [10, 10, 6]},
    "start": [1, 1, 1], "goal": [7, 7, 3], "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    "obstacles": [{"type": "box", "min": lo, "max": hi} for lo, hi in (
        ([4.5, 4.5, 0], [9.5, 9.5, 0.5]), ([4.5, 4.5, 5.5], [9.5, 9.5, 6]), ([4.5, 4.5, 0], [5, 9.5, 6]),
        ([9, 4.5, 0], [9.5, 9.5, 6]), ([4.5, 4.5, 0], [9.5, 5, 6]), ([4.5, 9, 0], [9.5, 9.5, 6]))],
}  # fmt: skip


@pytest.mark.parametrize(
    ("source", "planner", "params", "status"),
    [
        (SCENARIOS / "paper-map4.json", "msf-mtpo", {}, PlanStatus.EXACT),
        (SCENARIOS / "paper-map1.json", "astar-greedy", {"neighbourhood": 26}, PlanStatus.EXACT),
        (WALLED, "msf-mtpo", {}, PlanStatus.NO_PATH),
    ],
)
def test_plan_to_json_is_the_compact_dump_of_plan_to_dict(
    source: object, planner: str, params: dict[str, object], status: PlanStatus
) -> None:
    scenario = load_scenario(source)  # type: ignore[arg-type]
    result = plan(scenario, planner, **params)
    assert result.status is status
    expected = json.dumps(plan_to_dict(result, scenario, params), separators=(",", ":"), allow_nan=False)
    text = ScenarioText.of(scenario)
    assert plan_to_json(result, text, params) == expected
    assert plan_to_json(result, text, params) == expected  # the cached text is not consumed
