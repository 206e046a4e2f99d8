"""The scenario battery: every registered planner on the paper maps and on synthetic worlds, checked against
python-fcl (true shapes), the bounds, the end points and the vehicle limits."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msf_gcs import worlds
from planners import Scenario, load_scenario, normalised_costs, plan
from planners.pipeline import PIPELINES, PlanStatus
from tests.planners.fcl_oracle import ObstacleField

REPO = Path(__file__).resolve().parents[2]

BATTERY: dict[str, dict[str, Any]] = {
    "forest": worlds.cylinder_forest(11),
    "forest-0.5": worlds.cylinder_forest(12, resolution_m=0.5),
    "city": worlds.city_blocks(13),
    "window": worlds.window_wall(),
    "window-0.5": worlds.window_wall(resolution_m=0.5, window_m=1.6),
    "u-trap": worlds.u_trap(),
    "climb": worlds.climb_wall(max_pitch_deg=20.0),
    "climb-0.5": worlds.climb_wall(resolution_m=0.5, max_pitch_deg=25.0),
    # legs climbing near a 23 deg limit that turn by 71 deg: only the capped level-turn fillet fits
    "climb-turn-60": {
        **worlds.climb_wall(max_pitch_deg=23.0),
        "start": [7.613, 2.567, 1.195],
        "vehicle": {**worlds.climb_wall(max_pitch_deg=23.0)["vehicle"], "max_turn_deg": 60.0},
    },
}
for _name in ("paper-map1", "paper-map3", "paper-map5"):
    import json

    BATTERY[_name] = json.loads((REPO / "scenarios" / f"{_name}.json").read_text())

_FIELDS: dict[str, ObstacleField] = {}


def _field(name: str, scenario: Scenario) -> ObstacleField:
    if name not in _FIELDS:
        _FIELDS[name] = ObstacleField(scenario.obstacles)
    return _FIELDS[name]


def _check_path(name: str, scenario: Scenario, path: np.ndarray) -> None:
    np.testing.assert_array_equal(path[0], scenario.start_enu_m)
    np.testing.assert_array_equal(path[-1], scenario.goal_enu_m)
    assert np.all(path >= np.asarray(scenario.bounds.min_enu_m) - 1e-9)
    assert np.all(path <= np.asarray(scenario.bounds.max_enu_m) + 1e-9)
    # fcl's GJK is within ~3e-5 m on cylinders; the acceptance tolerance is 1 cm.
    assert _field(name, scenario).polyline_clearance(path) >= scenario.vehicle.r_safe_m - 1e-4


@pytest.mark.parametrize("planner", sorted(PIPELINES))
@pytest.mark.parametrize("name", sorted(BATTERY))
def test_every_planner_finds_a_safe_exact_path(name: str, planner: str) -> None:
    scenario = load_scenario(BATTERY[name])
    result = plan(scenario, planner)
    if planner == "msf-mtpo":
        assert result.status is PlanStatus.EXACT
    else:
        # The raw and greedy baselines do not shape their paths for the turn limit: a 90 deg grid turn under a
        # 60 deg limit must be reported as infeasible, never as exact.
        turns = [v for v in result.violations if v.startswith("turn ")]
        expected = PlanStatus.INFEASIBLE if turns else PlanStatus.EXACT
        assert result.status is expected and len(turns) == len(result.violations)
    _check_path(name, scenario, result.path_enu_m)
    assert result.metrics is not None
    assert result.metrics.min_clearance_m >= scenario.vehicle.r_safe_m - 1e-9
    assert result.expansions > 0


@pytest.mark.parametrize("neighbourhood", [26, 98])
@pytest.mark.parametrize("name", sorted(BATTERY))
def test_msf_mtpo_respects_limits_and_is_short(name: str, neighbourhood: int) -> None:
    scenario = load_scenario(BATTERY[name])
    ours = plan(scenario, "msf-mtpo", neighbourhood=neighbourhood)
    baseline = plan(scenario, "astar-greedy", neighbourhood=neighbourhood)
    assert ours.metrics is not None and baseline.metrics is not None
    assert ours.violations == ()
    assert ours.metrics.max_pitch_deg <= scenario.vehicle.max_pitch_deg + 1e-6
    assert ours.metrics.max_vertex_turn_deg <= scenario.vehicle.max_turn_deg + 1e-6
    assert ours.metrics.length_m <= 1.02 * baseline.metrics.length_m
    assert ours.metrics.turning_points <= baseline.metrics.turning_points + 1


@pytest.mark.parametrize("planner", sorted(PIPELINES))
def test_enclosed_goal_is_no_path(planner: str) -> None:
    result = plan(load_scenario(worlds.enclosed_goal()), planner)
    assert result.status is PlanStatus.NO_PATH
    assert len(result.path_enu_m) == 0 and result.metrics is None


def test_unknown_planner_and_parameter_are_value_errors() -> None:
    scenario = load_scenario(worlds.u_trap())
    with pytest.raises(ValueError, match="planner: unknown planner 'rrt'"):
        plan(scenario, "rrt")
    with pytest.raises(ValueError, match="colour: unknown parameter"):
        plan(scenario, "msf-mtpo", colour="red")
    with pytest.raises(ValueError, match="prune"):
        plan(scenario, "msf-mtpo", prune="sometimes")


def test_stages_shrink_turning_points() -> None:
    scenario = load_scenario(BATTERY["paper-map5"])
    result = plan(scenario, "msf-mtpo")
    raw, pruned = result.stages["search"], result.stages["pruned"]
    assert len(pruned) < len(raw)
    np.testing.assert_array_equal(result.waypoints_enu_m, pruned)
    assert result.timing_ms["total"] >= result.timing_ms["search"] > 0


def test_normalised_cost_ranks_msf_mtpo_first_on_map5() -> None:
    scenario = load_scenario(BATTERY["paper-map5"])
    metrics = [plan(scenario, p).metrics for p in ("msf-mtpo", "astar", "bidir-astar")]
    assert all(m is not None for m in metrics)
    costs = normalised_costs([m for m in metrics if m is not None])
    assert costs.shape == (3,)
    assert float(np.sum(costs)) == pytest.approx(1.0)
    assert int(np.argmin(costs)) == 0


def test_a_window_between_the_nodes_is_found_on_another_lattice() -> None:
    """A 1.6 m window leaves a 0.6 m corridor that no cell-centre node of the 1 m grid lies in."""
    scenario = load_scenario(worlds.window_wall(window_m=1.6))
    one = plan(scenario, "msf-mtpo", refine_grid=False)
    assert one.status is PlanStatus.NO_PATH
    result = plan(scenario, "msf-mtpo")
    assert result.status is PlanStatus.EXACT
    assert result.grid["attempts"] >= 2
    _check_path("window-1.6", scenario, result.path_enu_m)
    # it really goes through the window: it crosses the wall plane y = 10 inside the opening
    path = result.path_enu_m
    i = int(np.argmax(path[:, 1] >= 10.0))
    t = (10.0 - path[i - 1, 1]) / (path[i, 1] - path[i - 1, 1])
    crossing = path[i - 1] + t * (path[i] - path[i - 1])
    assert 11.2 + 0.5 - 1e-6 <= crossing[0] <= 12.8 - 0.5 + 1e-6
    assert 5.2 + 0.5 - 1e-6 <= crossing[2] <= 6.8 - 0.5 + 1e-6
