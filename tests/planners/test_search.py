"""Grid searches: optimal costs against an independent Dijkstra (scipy.sparse.csgraph), end points, no-path."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from msf_gcs import worlds
from planners import load_scenario
from planners.neighbourhood import move_set
from planners.search import SearchOutcome, SearchParams, _links, grid_search
from planners.world import CollisionChecker, build_world, pitch_ok


def _small_world(seed: int, max_pitch_deg: float = 45.0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    obstacles: list[dict[str, Any]] = []
    for _ in range(14):
        c = rng.uniform([1, 1, 0], [11, 11, 5])
        kind = rng.integers(3)
        if kind == 0:
            obstacles.append({"type": "box", "min": (c - 0.6).tolist(), "max": (c + rng.uniform(0.2, 1.2, 3)).tolist()})
        elif kind == 1:
            obstacles.append({"type": "cylinder", "center": c[:2].tolist(), "radius": 0.6, "z_min": 0, "z_max": c[2]})
        else:
            obstacles.append({"type": "sphere", "center": c.tolist(), "radius": float(rng.uniform(0.3, 1.0))})
    start, goal = [0.3, 0.4, 0.7], [11.6, 11.7, 5.2]
    obstacles = [o for o in obstacles if _clear(o, start) and _clear(o, goal)]
    return {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [12, 12, 6]},
        "start": start,
        "goal": goal,
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
        "vehicle": {"max_pitch_deg": max_pitch_deg},
        "obstacles": obstacles,
    }


def _clear(o: dict[str, Any], p: list[float]) -> bool:
    """The obstacle leaves the point at least 0.8 m of clearance (the loader checks r_safe = 0.8 here)."""
    doc = {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [12, 12, 6]},
        "start": p,
        "goal": p,
        "home": {"lat_deg": 0.0, "lon_deg": 0.0},
        "vehicle": {"radius_m": 0.8, "safety_margin_m": 0.0},
        "obstacles": [o],
    }
    try:
        load_scenario(doc)
    except ValueError:
        return False
    return True


def _dijkstra_cost(checker: CollisionChecker, start: np.ndarray, goal: np.ndarray, neighbourhood: int) -> float:
    """Shortest S-G cost over the explicit graph: every grid move checked by the exact capsule test."""
    w = checker.world
    moves = move_set(neighbourhood, w.max_pitch_deg)
    shape = w.shape
    n = int(np.prod(shape))
    idx = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    valid = w.clearance_m >= w.r_safe_m - 1e-9
    rows, cols, costs = [], [], []
    for move in moves:
        target = idx + move
        inside = np.all((target >= 0) & (target < shape), axis=1)
        src = np.nonzero(inside)[0]
        dst = (target[inside, 0] * shape[1] + target[inside, 1]) * shape[2] + target[inside, 2]
        keep = valid[src] & valid[dst]
        src, dst = src[keep], dst[keep]
        free = checker.segments_free(w.node_position(idx[src]), w.node_position(idx[dst]))
        rows.extend(src[free])
        cols.extend(dst[free])
        costs.extend([float(np.linalg.norm(move)) * w.resolution_m] * int(free.sum()))
    for point, virtual in ((start, n), (goal, n + 1)):
        nodes, node_cost = _links(checker, point, moves)
        rows.extend([virtual] * len(nodes) + list(nodes))
        cols.extend(list(nodes) + [virtual] * len(nodes))
        costs.extend(list(node_cost) * 2)
    if pitch_ok(start, goal, w.tan_pitch) and checker.segment_free(start, goal):
        rows.append(n)
        cols.append(n + 1)
        costs.append(float(np.linalg.norm(goal - start)))
    graph = coo_matrix((costs, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
    return float(dijkstra(graph, directed=True, indices=n)[n + 1])


@pytest.mark.parametrize("neighbourhood", [26, 98])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_searches_are_optimal_against_dijkstra(seed: int, neighbourhood: int) -> None:
    scenario = load_scenario(_small_world(seed, max_pitch_deg=45.0 if seed % 2 == 0 else 25.0))
    checker = CollisionChecker(build_world(scenario, longest_move_cells=math.sqrt(12.0)))
    start, goal = np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m)
    reference = _dijkstra_cost(checker, start, goal, neighbourhood)
    assert math.isfinite(reference)
    for bidirectional in (False, True):
        result = grid_search(
            checker, start, goal, SearchParams(neighbourhood=neighbourhood, bidirectional=bidirectional)
        )
        assert result.outcome is SearchOutcome.FOUND
        assert result.cost_m == pytest.approx(reference, rel=1e-9)
        np.testing.assert_array_equal(result.path_enu_m[0], start)
        np.testing.assert_array_equal(result.path_enu_m[-1], goal)
        assert checker.check_path(result.path_enu_m)
        assert result.expansions > 0


@pytest.mark.parametrize("bidirectional", [False, True])
def test_enclosed_goal_is_no_path(bidirectional: bool) -> None:
    scenario = load_scenario(worlds.enclosed_goal())
    checker = CollisionChecker(build_world(scenario))
    result = grid_search(
        checker,
        np.array(scenario.start_enu_m),
        np.array(scenario.goal_enu_m),
        SearchParams(bidirectional=bidirectional),
    )
    assert result.outcome is SearchOutcome.NO_PATH
    assert len(result.path_enu_m) == 0
    # The search ends by exhausting a finite graph, not a timeout: it expands at most every free node.
    assert result.expansions <= int(np.sum(checker.world.clearance_m >= checker.r_safe_m)) + 2


def test_bidirectional_stops_early_on_an_enclosed_goal() -> None:
    """The reverse queue empties inside the room, so the bidirectional search expands far fewer nodes."""
    scenario = load_scenario(worlds.enclosed_goal())
    checker = CollisionChecker(build_world(scenario))
    s, g = np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m)
    one = grid_search(checker, s, g, SearchParams(bidirectional=False))
    two = grid_search(checker, s, g, SearchParams(bidirectional=True))
    assert two.expansions < one.expansions / 2


def test_budget_is_a_status() -> None:
    scenario = load_scenario(worlds.u_trap())
    checker = CollisionChecker(build_world(scenario))
    result = grid_search(
        checker, np.array(scenario.start_enu_m), np.array(scenario.goal_enu_m), SearchParams(max_expansions=50)
    )
    assert result.outcome is SearchOutcome.BUDGET_EXHAUSTED
    assert result.expansions == 50


def test_search_params_validate() -> None:
    with pytest.raises(ValueError, match="neighbourhood"):
        SearchParams(neighbourhood=8)
    with pytest.raises(ValueError, match="max_expansions"):
        SearchParams(max_expansions=0)


def test_move_sets() -> None:
    assert len(move_set(26, 90.0)) == 26
    assert len(move_set(98, 90.0)) == 98
    assert not any(m[2] != 0 and m[0] == 0 and m[1] == 0 for m in move_set(26, 45.0))
    tight = move_set(26, 10.0)
    pitches = np.degrees(np.arctan2(np.abs(tight[:, 2]), np.hypot(tight[:, 0], tight[:, 1])))
    assert np.all(pitches <= 10.0 + 1e-9) and np.any(tight[:, 2] != 0)


@pytest.mark.parametrize("max_pitch_deg", [90.0, 45.0, 20.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_link_kernel_matches_the_numpy_links(seed: int, max_pitch_deg: float) -> None:
    from planners.search import _links_numpy

    checker = CollisionChecker(build_world(load_scenario(_small_world(seed, max_pitch_deg))))
    moves = move_set(26, max_pitch_deg)
    rng = np.random.default_rng(seed)
    for point in rng.uniform([0.2, 0.2, 0.2], [11.8, 11.8, 5.8], size=(20, 3)):
        got, want = _links(checker, point, moves), _links_numpy(checker, point, moves)
        assert np.array_equal(got[0], want[0])
        assert np.array_equal(got[1], want[1])


@pytest.mark.parametrize("bidirectional", [False, True], ids=["astar", "bidirectional"])
def test_reused_work_arrays_give_the_fresh_result(bidirectional: bool) -> None:
    """Searches reuse the pooled work arrays (``search.work_arrays``): a search after others on a larger and a
    smaller lattice returns exactly what it returns with fresh arrays."""
    from planners import search
    from planners.search import return_work_arrays, work_arrays

    params = SearchParams(bidirectional=bidirectional)
    cases = [load_scenario(_small_world(seed)) for seed in (3, 4)]
    large = load_scenario(worlds.cylinder_forest(0))

    def run(scenario: Any) -> tuple[SearchOutcome, np.ndarray, int]:
        checker = CollisionChecker(build_world(scenario))
        start, goal = np.asarray(scenario.start_enu_m), np.asarray(scenario.goal_enu_m)
        found = grid_search(checker, start, goal, params)
        return found.outcome, found.path_enu_m, found.expansions

    with search._pool_lock:
        search._pool.clear()
    fresh = []
    for scenario in cases:  # each with fresh arrays: the pool emptied before each
        fresh.append(run(scenario))
        with search._pool_lock:
            search._pool.clear()
    run(large)  # leaves labels, parents and states of another lattice in the pooled arrays
    kept = work_arrays(1, 1)
    return_work_arrays(kept)
    reused = [run(s) for s in cases]
    for (o1, p1, e1), (o2, p2, e2) in zip(fresh, reused, strict=True):
        assert o1 is o2 is SearchOutcome.FOUND
        assert e1 == e2
        np.testing.assert_array_equal(p1, p2)
    again = work_arrays(1, 1)
    assert again[0] is kept[0]  # the same arrays, not new ones
    other = work_arrays(1, 1)
    assert other[0] is not kept[0]  # lent to one search at a time: a second borrower gets another set
    return_work_arrays(again)
    return_work_arrays(other)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_octile_slack_kernel_matches_the_numpy_slack_bit_for_bit(seed: int) -> None:
    """The search's keys, and so its path, depend on the last bit of the slack: the kernel computes it exactly as
    the numpy version does, on the real links of random points (and 0 without links)."""
    from planners.search import _octile_slack
    from planners.search_kernels import octile_slack

    checker = CollisionChecker(build_world(load_scenario(_small_world(seed))))
    w = checker.world
    moves = move_set(26, w.max_pitch_deg)
    rng = np.random.default_rng(seed)
    for point in rng.uniform([0.2, 0.2, 0.2], [11.8, 11.8, 5.8], size=(30, 3)):
        nodes, _ = _links(checker, point, moves)
        assert octile_slack(point, nodes, w.shape, w.origin_m, w.resolution_m) == _octile_slack(w, point, nodes)
    empty = np.empty(0, dtype=np.int64)
    assert octile_slack(point, empty, w.shape, w.origin_m, w.resolution_m) == 0.0 == _octile_slack(w, point, empty)


def test_pooled_link_indices_are_cleared_after_every_search() -> None:
    """The pooled start and goal link indices are all zero between searches (a search sets its links' entries and
    clears them again), also after a search that ends without a path or out of budget."""
    from planners import search

    scenario = load_scenario(_small_world(5))
    checker = CollisionChecker(build_world(scenario))
    start, goal = np.asarray(scenario.start_enu_m), np.asarray(scenario.goal_enu_m)
    for params in (SearchParams(), SearchParams(bidirectional=False), SearchParams(max_expansions=3)):
        grid_search(checker, start, goal, params)
        with search._pool_lock:
            assert search._pool
            for work in search._pool:
                assert not np.any(work[5]) and not np.any(work[6])


def test_a_larger_lattice_replaces_the_pooled_arrays_that_do_not_fit() -> None:
    from planners import search
    from planners.search import return_work_arrays, work_arrays

    with search._pool_lock:
        search._pool.clear()
    small = work_arrays(10, 1)
    return_work_arrays(small)
    large = work_arrays(1000, 2)  # the small set does not fit: replaced, not kept beside it
    assert large[0].shape[0] >= 2 * 1002 and large[3].shape[0] >= 1000
    with search._pool_lock:
        assert search._pool == []
    return_work_arrays(large)
    assert work_arrays(10, 1)[0] is large[0]  # the large set serves the small lattice too


@pytest.mark.parametrize("pad", [1, 2, 3])
def test_padded_clearance_is_the_field_grown_by_never_free_nodes(pad: int) -> None:
    """``search_kernels.pad_clearance`` (each entry written once) gives the clearance field with ``pad`` nodes of
    ``-1`` on every side, and leaves the rest of a larger buffer alone."""
    from planners.search_kernels import pad_clearance

    w = build_world(load_scenario(_small_world(6)))
    shape = tuple(int(v) for v in w.shape)
    want = np.full(tuple(n + 2 * pad for n in shape), -1.0)
    want[pad:-pad, pad:-pad, pad:-pad] = w.clearance_m.reshape(shape)
    out = np.full(want.size + 5, 7.0)
    pad_clearance(w.clearance_m, w.shape, pad, out)
    np.testing.assert_array_equal(out[: want.size], want.reshape(-1))
    np.testing.assert_array_equal(out[want.size :], 7.0)


@pytest.mark.parametrize("pad", [0, 1, 2])
def test_link_kernel_returns_the_padded_ids_of_its_nodes(pad: int) -> None:
    from planners.search import _padded_links, _to_padded

    checker = CollisionChecker(build_world(load_scenario(_small_world(7))))
    moves = move_set(26, 45.0)
    rng = np.random.default_rng(pad)
    for point in rng.uniform([0.2, 0.2, 0.2], [11.8, 11.8, 5.8], size=(20, 3)):
        flat, padded, cost = _padded_links(checker, point, moves, None, pad)
        want_flat, want_cost = _links(checker, point, moves)
        np.testing.assert_array_equal(flat, want_flat)
        np.testing.assert_array_equal(cost, want_cost)
        np.testing.assert_array_equal(padded, _to_padded(flat, checker.world.shape, pad))


def test_padded_path_gives_the_node_positions_bit_for_bit() -> None:
    """The path points of padded-grid ids (``search_kernels.padded_path``) are those of ``World.node_position``
    on the unpadded indices, with the exact start and goal at the ends; its length is the polyline's."""
    from planners.search_kernels import padded_path

    w = build_world(load_scenario(_small_world(8)), node_offset=0.0, resolution_m=0.37)
    pad = 2
    shape = w.shape
    py, pz = shape[1] + 2 * pad, shape[2] + 2 * pad
    rng = np.random.default_rng(8)
    idx = np.stack([rng.integers(0, shape[k], 40) for k in range(3)], axis=-1)
    inner = ((idx[:, 0] + pad) * py + idx[:, 1] + pad) * pz + idx[:, 2] + pad
    start, goal = np.array([0.3, 0.4, 0.7]), np.array([11.6, 11.7, 5.2])
    nodes = np.concatenate([[-1], inner, [-2]]).astype(np.int64)  # the ends' ids are not read
    got, length = padded_path(nodes, shape + 2 * pad, pad, w.origin_m, w.resolution_m, start, goal)
    want = np.vstack([start[None, :], w.node_position(idx), goal[None, :]])
    np.testing.assert_array_equal(got, want)
    assert length == pytest.approx(float(np.sum(np.linalg.norm(np.diff(want, axis=0), axis=1))), rel=1e-12)
