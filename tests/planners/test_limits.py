"""Flyable or honest: on the limit-bound battery (``msf_gcs.limit_worlds``) no plan is ``exact`` with a violation,
and wherever the reference search with the limits finds a flyable path the pipeline's plan is ``exact``."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msf_gcs import limit_worlds
from planners import load_scenario, plan
from planners.inflection import PruneParams, turning_points, vertex_turns_deg
from planners.metrics import max_vertex_turn_deg
from planners.neighbourhood import move_set
from planners.pipeline import PlanStatus
from planners.turn_search import _links, turn_prune, turn_search, within_turn_limit
from planners.world import CollisionChecker, build_world
from tests.planners.limit_check import flight_problems, path_problems, reference_finds

BATTERY = {doc["name"]: doc for doc in limit_worlds.limit_battery(size="test")}


@pytest.mark.parametrize("name", sorted(BATTERY))
def test_limit_bound_plan_is_flyable_or_not_exact(name: str) -> None:
    scenario = load_scenario(BATTERY[name])
    result = plan(scenario)
    problems = flight_problems(scenario, result) if result.metrics is not None else ["no path"]
    if result.status is PlanStatus.EXACT:
        assert problems == [] and result.violations == ()
    if reference_finds(scenario):
        assert result.status is PlanStatus.EXACT, (result.status, result.violations)


def test_issue_wall_example_is_flown_over_within_the_limits() -> None:
    """Issue 11: a 16 m wall across the map 5 m ahead, 35 deg pitch, 90 deg turns: exact, 45-65 m."""
    scenario = load_scenario(limit_worlds.wall_climb())
    result = plan(scenario)
    assert result.status is PlanStatus.EXACT and result.metrics is not None
    assert 45.0 <= result.metrics.length_m <= 65.0
    assert result.metrics.max_vertex_turn_deg <= 90.0 + 1e-6
    assert result.metrics.max_pitch_deg <= 35.0 + 1e-6
    assert path_problems(scenario, result.path_enu_m) == []
    assert result.grid.get("limit_search") == 1.0
    # without the limit-aware stage the same pipeline reports the sharp turnarounds instead of flying them
    plain = plan(scenario, limit_search=False)
    assert plain.status is PlanStatus.INFEASIBLE
    assert any(v.startswith("turn ") for v in plain.violations)


def _python_reference_cost(
    checker: CollisionChecker, start: np.ndarray, goal: np.ndarray, max_turn_deg: float
) -> float:
    """Dijkstra over (node, incoming direction) states in plain Python, every move checked by ``check_motion``
    and every turn by ``arccos``: the state graph ``turn_search`` claims to search, built independently."""
    w = checker.world
    moves = move_set(26, w.max_pitch_deg)
    shape = w.shape

    def pos(v: int) -> np.ndarray:
        return np.asarray(
            w.node_position(np.array([v // (shape[1] * shape[2]), (v // shape[2]) % shape[1], v % shape[2]]))
        )

    def turn_ok(a: np.ndarray, b: np.ndarray) -> bool:
        cos = float(a @ b) / (float(np.linalg.norm(a)) * float(np.linalg.norm(b)))
        return math.degrees(math.acos(min(max(cos, -1.0), 1.0))) <= max_turn_deg + 1e-6

    start_nodes, start_cost = _links(checker, start)
    goal_nodes, goal_cost = _links(checker, goal)
    goal_link = dict(zip(goal_nodes.tolist(), goal_cost.tolist(), strict=True))
    best = math.inf
    if checker.check_motion(start, goal):
        best = float(np.linalg.norm(goal - start))
    dist: dict[tuple[int, tuple[float, ...]], float] = {}
    heap: list[tuple[float, int, tuple[float, ...]]] = []
    for v, c in zip(start_nodes.tolist(), start_cost.tolist(), strict=True):
        heapq.heappush(heap, (c, v, tuple(pos(v) - start)))
    while heap:
        d, v, incoming = heapq.heappop(heap)
        if d >= best or dist.get((v, incoming), math.inf) <= d:
            continue
        dist[(v, incoming)] = d
        here, din = pos(v), np.asarray(incoming)
        if v in goal_link and turn_ok(din, goal - here):
            best = min(best, d + goal_link[v])
        for m in moves:
            idx = np.array([v // (shape[1] * shape[2]), (v // shape[2]) % shape[1], v % shape[2]]) + m
            if np.any(idx < 0) or np.any(idx >= shape) or not turn_ok(din, m.astype(float)):
                continue
            there = np.asarray(w.node_position(idx))
            if checker.check_motion(here, there):
                u = int((idx[0] * shape[1] + idx[1]) * shape[2] + idx[2])
                heapq.heappush(heap, (d + float(np.linalg.norm(there - here)), u, tuple(float(x) for x in m)))
    return best


@pytest.mark.parametrize(("pitch", "turn"), [(35.0, 90.0), (45.0, 60.0), (45.0, 45.0), (20.0, 90.0)])
def test_turn_search_is_the_shortest_path_of_the_state_graph(pitch: float, turn: float) -> None:
    doc = limit_worlds.wall_climb(pitch_deg=pitch, turn_deg=turn)
    doc["bounds"]["max"] = [7.0, 8.0, 6.0]
    doc["obstacles"] = [{"type": "box", "min": [0.0, 3.5, 0.0], "max": [7.0, 4.5, 3.0]}]
    doc["start"], doc["goal"] = [3.4, 1.3, 1.2], [3.6, 6.8, 1.6]
    scenario = load_scenario(doc)
    checker = CollisionChecker(build_world(scenario))
    start, goal = np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m)
    found = turn_search(checker, start, goal, turn)
    assert math.isfinite(found.cost_m)
    assert found.cost_m == pytest.approx(_python_reference_cost(checker, start, goal, turn), abs=1e-9)
    assert path_problems(scenario, found.path_enu_m) == []


def test_turn_search_finds_no_path_when_the_turn_limit_closes_the_lattice() -> None:
    """A hairpin under a 20 deg turn limit: no two of the 26 moves (pitch-limited to 30 deg) that differ in
    heading are within 20 deg, so the lattice holds no turnaround. The plan is then exact only if flyable
    (smoothing may still round the corners in 10 deg chords)."""
    scenario = load_scenario(limit_worlds.hairpin(corridor_m=2.0, turn_deg=20.0))
    checker = CollisionChecker(build_world(scenario))
    found = turn_search(checker, np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m), 20.0)
    assert not math.isfinite(found.cost_m)
    result = plan(scenario)
    assert result.status is not PlanStatus.EXACT or flight_problems(scenario, result) == []


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    pitch=st.sampled_from([15.0, 20.0, 25.0, 30.0, 35.0]),
    turn=st.sampled_from([45.0, 60.0, 90.0]),
    slack=st.sampled_from([0.0, 0.01, math.inf]),
    seed=st.integers(0, 1000),
)
def test_turn_prune_keeps_every_limit(pitch: float, turn: float, slack: float, seed: int) -> None:
    scenario = load_scenario(
        limit_worlds.wall_climb(pitch_deg=pitch, turn_deg=turn, height_m=9.0, gap_m=4.0, seed=seed)
    )
    checker = CollisionChecker(build_world(scenario))
    raw = turn_search(checker, np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m), turn).path_enu_m
    assert len(raw) and within_turn_limit(raw, turn)
    pruned = turn_prune(raw, checker, turn, PruneParams(length_slack=slack), slide=False)
    np.testing.assert_array_equal(pruned[[0, -1]], raw[[0, -1]])
    assert within_turn_limit(pruned, turn) and checker.check_path(pruned)
    assert (
        np.sum(np.linalg.norm(np.diff(pruned, axis=0), axis=1))
        <= np.sum(np.linalg.norm(np.diff(raw, axis=0), axis=1)) + 1e-9
    )
    assert len(turning_points(pruned)) <= len(turning_points(raw))
    slid = turn_prune(raw, checker, turn, PruneParams(length_slack=slack))
    assert within_turn_limit(slid, turn) and checker.check_path(slid)


def test_a_vanishing_segment_does_not_hide_a_corner_from_the_end_check() -> None:
    """A 90 deg corner split by a 1.4e-9 m diagonal segment into two 45 deg turns is still a 90 deg corner."""
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0 + 1e-9, 1e-9, 0.0], [1.0 + 1e-9, 1.0, 0.0]])
    assert vertex_turns_deg(path).max() == pytest.approx(45.0)
    assert max_vertex_turn_deg(path) == pytest.approx(90.0)
    assert not within_turn_limit(path, 60.0)
