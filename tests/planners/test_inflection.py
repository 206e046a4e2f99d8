"""Inflection-point correction: properties over random grid paths (hypothesis) and DP against greedy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from msf_gcs import worlds
from planners import load_scenario
from planners.inflection import PruneParams, prune_path, turning_points, vertex_turns_deg
from planners.search import SearchParams, grid_search
from planners.world import CollisionChecker, build_world

_SCENARIOS = [worlds.cylinder_forest(s, count=50) for s in range(3)] + [worlds.city_blocks(1), worlds.u_trap()]


@pytest.fixture(scope="module")
def searched() -> list[tuple[CollisionChecker, np.ndarray]]:
    out = []
    for doc in _SCENARIOS:
        scenario = load_scenario(doc)
        checker = CollisionChecker(build_world(scenario))
        result = grid_search(checker, np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m), SearchParams())
        out.append((checker, result.path_enu_m))
    return out


def _is_subsequence(small: np.ndarray, big: np.ndarray) -> bool:
    j = 0
    for p in big:
        if j < len(small) and np.array_equal(p, small[j]):
            j += 1
    return j == len(small)


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


@pytest.mark.parametrize(("method", "slack"), [("dp", 0.01), ("dp", 0.0), ("dp", math.inf), ("greedy", 0.0)])
@pytest.mark.parametrize("candidates", ["turns", "all"])
def test_pruned_path_properties(searched: list, method: str, slack: float, candidates: str) -> None:
    params = PruneParams(method=method, candidates=candidates, length_slack=slack)
    for checker, raw in searched:
        pruned = prune_path(raw, checker, params)
        np.testing.assert_array_equal(pruned[0], raw[0])
        np.testing.assert_array_equal(pruned[-1], raw[-1])
        assert _is_subsequence(pruned, raw)
        assert _length(pruned) <= _length(raw) + 1e-9
        assert checker.check_path(pruned)


def test_dp_never_has_more_turns_than_greedy(searched: list) -> None:
    for checker, raw in searched:
        dp = prune_path(raw, checker, PruneParams(method="dp", candidates="all", length_slack=math.inf))
        greedy = prune_path(raw, checker, PruneParams(method="greedy", candidates="all"))
        assert len(dp) <= len(greedy)


def test_dp_finds_fewer_turns_than_greedy() -> None:
    """Greedy extends p0 -> p2 as far as it can and is then forced through p3; the DP sees p0 -> p1 -> p4."""
    doc = worlds.window_wall()
    doc["bounds"] = {"min": [0, 0, 0], "max": [15, 12, 4]}
    doc["start"], doc["goal"] = [1.0, 1.0, 2.0], [13.0, 9.0, 2.0]
    doc["obstacles"] = [
        {"type": "box", "min": [10.2, 3.7, 0.0], "max": [10.8, 4.3, 4.0]},  # blocks p2 -> p4
        {"type": "box", "min": [4.8, 2.7, 0.0], "max": [5.2, 3.1, 4.0]},  # blocks p0 -> p3 and p0 -> p4
    ]
    checker = CollisionChecker(build_world(load_scenario(doc)))
    path = np.array([[1, 1, 2], [5, 1, 2], [9, 1, 2], [9, 5, 2], [13, 9, 2]], dtype=float)
    assert checker.check_path(path)
    greedy = prune_path(path, checker, PruneParams(method="greedy", candidates="all"))
    dp = prune_path(path, checker, PruneParams(method="dp", candidates="all", length_slack=math.inf))
    np.testing.assert_array_equal(greedy, path[[0, 2, 3, 4]])
    np.testing.assert_array_equal(dp, path[[0, 1, 4]])


def test_turn_index_is_the_shared_vertex() -> None:
    """NOTES.md Sec. 3: the angle between nu_i and nu_{i+1} belongs to vertex p_{i+1}."""
    path = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0]], dtype=float)
    np.testing.assert_allclose(vertex_turns_deg(path), [0.0, 90.0, 0.0])
    np.testing.assert_array_equal(turning_points(path), [2])


def test_params_validate() -> None:
    with pytest.raises(ValueError, match="method"):
        PruneParams(method="best")
    with pytest.raises(ValueError, match="candidates"):
        PruneParams(candidates="some")


def test_slide_vertices_shortens_and_stays_flyable(searched: list) -> None:
    from planners.inflection import slide_vertices

    for checker, raw in searched:
        pruned = prune_path(raw, checker, PruneParams())
        slid = slide_vertices(pruned, checker)
        assert slid.shape == pruned.shape
        np.testing.assert_array_equal(slid[[0, -1]], pruned[[0, -1]])
        assert _length(slid) <= _length(pruned) + 1e-9
        assert checker.check_path(slid)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    count=st.integers(5, 60),
    pitch=st.sampled_from([15.0, 25.0, 35.0, 45.0, 90.0]),
    goal=st.tuples(st.floats(10.0, 19.0), st.floats(10.0, 19.0), st.floats(1.0, 9.0)),
    neighbourhood=st.sampled_from([26, 98]),
    bidirectional=st.booleans(),
    slack=st.sampled_from([0.0, 0.01, 0.05, math.inf]),
)
def test_dp_never_leaves_more_turning_points_than_greedy_on_the_same_path(
    seed: int,
    count: int,
    pitch: float,
    goal: tuple[float, float, float],
    neighbourhood: int,
    bidirectional: bool,
    slack: float,
) -> None:
    doc = worlds.random_boxes(seed, size=(20.0, 20.0, 10.0), count=count, max_side_m=3.0)
    doc["vehicle"]["max_pitch_deg"] = pitch
    doc["goal"] = list(goal)
    try:
        scenario = load_scenario(doc)
    except ValueError:
        assume(False)
    checker = CollisionChecker(build_world(scenario))
    params = SearchParams(neighbourhood=neighbourhood, bidirectional=bidirectional)
    raw = grid_search(checker, np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m), params).path_enu_m
    assume(len(raw) > 0)
    dp = prune_path(raw, checker, PruneParams(length_slack=slack))
    greedy = prune_path(raw, checker, PruneParams(method="greedy"))
    assert len(turning_points(dp, 1e-3)) <= len(turning_points(greedy, 1e-3))
    assert checker.check_path(dp) and _is_subsequence(dp, raw)
