"""Inflection-point correction: properties over random grid paths (hypothesis) and DP against greedy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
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


@pytest.mark.parametrize(("name", "dp_turns", "greedy_turns"), [("paper-map4", 8, 9), ("paper-map5", 11, 12)])
def test_dp_beats_greedy_on_paper_maps(scenario_dir, name: str, dp_turns: int, greedy_turns: int) -> None:  # type: ignore[no-untyped-def]
    """Measured on the plain A* path: the paper's greedy rule keeps turning points the DP removes."""
    scenario = load_scenario(scenario_dir / f"{name}.json")
    checker = CollisionChecker(build_world(scenario))
    s, g = np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m)
    raw = grid_search(checker, s, g, SearchParams(bidirectional=False)).path_enu_m
    assert len(prune_path(raw, checker, PruneParams(method="dp", length_slack=math.inf))) - 2 == dp_turns
    assert len(prune_path(raw, checker, PruneParams(method="greedy"))) - 2 == greedy_turns


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), cut=st.integers(2, 12))
def test_pruning_random_subpaths(searched: list, seed: int, cut: int) -> None:
    """Any contiguous piece of a searched path prunes to a flyable subsequence with its end points."""
    checker, raw = searched[seed % len(searched)]
    rng = np.random.default_rng(seed)
    i = int(rng.integers(0, max(1, len(raw) - cut)))
    piece = raw[i : i + cut]
    for method in ("dp", "greedy"):
        pruned = prune_path(piece, checker, PruneParams(method=method))
        assert _is_subsequence(pruned, piece)
        np.testing.assert_array_equal(pruned[[0, -1]], piece[[0, -1]])
        assert _length(pruned) <= _length(piece) + 1e-9
        assert checker.check_path(pruned)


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
