"""The baselines of the paper's comparison and the pure peers: every one through the exact end check on the scenario
battery, reproducible from its seed, and never reporting a violating path as exact; MSF-MTPO unchanged by them."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from msf_gcs import worlds
from planners import PIPELINES, PLANNERS, load_scenario, plan
from planners.baselines import BASELINES
from planners.pipeline import PlanStatus
from tests.planners.limit_check import turns_deg
from tests.planners.test_pipeline import BATTERY, _field

# small budgets: the battery checks behaviour, not quality
FAST: dict[str, dict[str, Any]] = {name: {"nfe": 600} for name, b in BASELINES.items() if b.stochastic}
FAST.update({"rrt-improved": {"samples": 4000}, "rrt-improved-los": {"samples": 4000}})


def _oracle_violations(name: str, scenario: Any, path: np.ndarray) -> list[str]:
    """What an independent check (fcl distances, numpy angles) finds wrong with a path."""
    v = scenario.vehicle
    found = []
    if _field(name, scenario).polyline_clearance(path) < v.r_safe_m - 1e-4:
        found.append("clearance")
    d = np.diff(path, axis=0)
    pitch = np.degrees(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))
    if len(pitch) and pitch.max() > v.max_pitch_deg + 1e-4:
        found.append("pitch")
    turns = turns_deg(path)  # a vanishing segment merged into the next, so it cannot hide a corner
    if len(turns) and turns.max() > v.max_turn_deg + 1e-4:
        found.append("turn")
    if np.any(path < np.asarray(scenario.bounds.min_enu_m) - 1e-9) or np.any(
        path > np.asarray(scenario.bounds.max_enu_m) + 1e-9
    ):
        found.append("bounds")
    return found


def test_planners_lists_the_pipeline_and_the_baselines() -> None:
    expected = {"astar", "astar-improved", "rrt-improved", "rrt-improved-los", "pso", "pso-improved", "icssa",
                "ba", "iwoa", "misao", "theta-star", "lazy-theta-star"}  # fmt: skip
    assert expected <= set(PLANNERS)
    assert set(PLANNERS) == set(PIPELINES) | set(BASELINES)


@pytest.mark.parametrize("planner", sorted(BASELINES))
@pytest.mark.parametrize("name", sorted(BATTERY))
def test_baseline_paths_pass_the_exact_check_or_are_infeasible(name: str, planner: str) -> None:
    scenario = load_scenario(BATTERY[name])
    result = plan(scenario, planner, **FAST.get(planner, {}))
    if result.status is PlanStatus.BUDGET_EXHAUSTED:
        assert BASELINES[planner].stochastic and result.metrics is None and len(result.path_enu_m) == 0
        return
    path = result.path_enu_m
    np.testing.assert_array_equal(path[0], scenario.start_enu_m)
    np.testing.assert_array_equal(path[-1], scenario.goal_enu_m)
    oracle = _oracle_violations(name, scenario, path)
    assert result.metrics is not None and result.expansions > 0
    if result.status is PlanStatus.EXACT:
        assert oracle == [] and result.violations == ()
    else:
        assert result.status is PlanStatus.INFEASIBLE
        kinds = {"path": "bounds"}  # "path leaves the bounds"
        assert sorted({kinds.get(v.split()[0], v.split()[0]) for v in result.violations}) == sorted(set(oracle))


def test_graph_baselines_find_exact_paths_on_the_paper_maps() -> None:
    for name in ("paper-map1", "paper-map3", "paper-map5"):
        scenario = load_scenario(BATTERY[name])
        ours = plan(scenario, "msf-mtpo")
        assert ours.metrics is not None
        for planner in ("astar-improved", "theta-star", "lazy-theta-star"):
            result = plan(scenario, planner)
            assert result.status is PlanStatus.EXACT, (name, planner, result.violations)
            assert result.metrics is not None
            # any-angle paths are near the shortest; improved A*'s penalties make it longer than plain A*
            if "theta" in planner:
                assert result.metrics.length_m <= 1.05 * ours.metrics.length_m


@pytest.mark.parametrize("planner", sorted(BASELINES))
def test_enclosed_goal_is_never_exact(planner: str) -> None:
    result = plan(load_scenario(worlds.enclosed_goal()), planner, **FAST.get(planner, {}))
    if BASELINES[planner].stochastic and "rrt" not in planner:
        assert result.status is PlanStatus.INFEASIBLE and result.violations  # an optimiser always returns a path
    elif "rrt" in planner:
        assert result.status is PlanStatus.BUDGET_EXHAUSTED
    else:
        assert result.status is PlanStatus.NO_PATH


@pytest.mark.parametrize("planner", sorted(p for p, b in BASELINES.items() if b.stochastic))
def test_same_seed_same_path(planner: str) -> None:
    scenario = load_scenario(BATTERY["paper-map1"])
    params = FAST.get(planner, {})
    a = plan(scenario, planner, seed=3, **params)
    b = plan(scenario, planner, seed=3, **params)
    c = plan(scenario, planner, seed=4, **params)
    np.testing.assert_array_equal(a.path_enu_m, b.path_enu_m)
    assert a.expansions == b.expansions
    assert not np.array_equal(a.path_enu_m, c.path_enu_m)


@pytest.mark.parametrize("planner", sorted(p for p, b in BASELINES.items() if b.stochastic and "rrt" not in p))
def test_optimisers_spend_exactly_the_budget_and_converge_monotonically(planner: str) -> None:
    result = plan(load_scenario(BATTERY["paper-map1"]), planner, nfe=777)
    assert result.expansions == 777
    trace = result.convergence
    assert trace[-1, 0] == 777 and np.all(np.diff(trace[:, 0]) > 0) and np.all(np.diff(trace[:, 1]) <= 0)


def test_msf_mtpo_is_unchanged_by_the_baselines() -> None:
    """The dispatch leaves the pipeline alone: the same path before and after every baseline ran in-process."""
    scenario = load_scenario(BATTERY["paper-map5"])
    before = plan(scenario, "msf-mtpo")
    for planner in BASELINES:
        plan(scenario, planner, **FAST.get(planner, {}))
    after = plan(scenario, "msf-mtpo")
    np.testing.assert_array_equal(before.path_enu_m, after.path_enu_m)
    assert before.expansions == after.expansions and before.status is PlanStatus.EXACT
    assert after.convergence.shape == (0, 2)


def test_bad_baseline_parameters_are_value_errors_naming_them() -> None:
    scenario = load_scenario(worlds.u_trap())
    with pytest.raises(ValueError, match="colour: unknown parameter"):
        plan(scenario, "ba", colour="red")
    with pytest.raises(ValueError, match="nfe: must be an integer >= 1"):
        plan(scenario, "misao", nfe=0)
    with pytest.raises(ValueError, match="seed: must be an integer >= 0"):
        plan(scenario, "rrt-improved", seed=-1)
    with pytest.raises(ValueError, match="neighbourhood: unknown parameter"):
        plan(scenario, "theta-star", neighbourhood=98)
    with pytest.raises(ValueError, match="init_spread"):
        plan(scenario, "pso", init_spread=math.inf)
