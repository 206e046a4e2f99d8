"""World model: the exact segment test, the clearance field and the clearance proof against python-fcl."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msf_gcs import worlds
from planners import load_scenario
from planners.search_kernels import clearance_proves_free
from planners.world import CollisionChecker, build_world
from planners.world_kernels import build_broadphase
from tests.planners.fcl_oracle import segment_obstacle_distance


@pytest.fixture(scope="module")
def forest() -> CollisionChecker:
    return CollisionChecker(build_world(load_scenario(worlds.cylinder_forest(3, count=40))))


def _oracle_clearance(checker: CollisionChecker, a: np.ndarray, b: np.ndarray, scenario_obstacles: tuple) -> float:
    return min(segment_obstacle_distance(a, b, o) for o in scenario_obstacles)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segment_free_agrees_with_fcl(seed: int) -> None:
    """Random segments, half of them hugging the bounds (where the grid's outer cells are clamped)."""
    scenario = load_scenario(worlds.city_blocks(seed))
    checker = CollisionChecker(build_world(scenario))
    rng = np.random.default_rng(seed)
    high = np.asarray(scenario.bounds.max_enu_m)
    agree_free = agree_blocked = 0
    for i in range(400):
        a = rng.uniform(0, high)
        b = a + rng.normal(0, 4.0, size=3)
        if i % 2:
            a[i % 3] = rng.uniform(0.0, 0.6)
            b[(i + 1) % 3] = high[(i + 1) % 3] - rng.uniform(0.0, 0.6)
        b = np.clip(b, 0, high)
        truth = _oracle_clearance(checker, a, b, scenario.obstacles)
        if abs(truth - checker.r_safe_m) < 1e-3:
            continue  # too close to the threshold for fcl's tolerance to decide
        free = checker.segment_free(a, b)
        assert free == (truth >= checker.r_safe_m), (a, b, truth)
        agree_free += free
        agree_blocked += not free
    assert agree_free > 50 and agree_blocked > 50


def test_clearance_field_is_exact_at_nodes(forest: CollisionChecker) -> None:
    w = forest.world
    rng = np.random.default_rng(2)
    cap = float(np.max(w.clearance_m))
    for flat in rng.integers(0, len(w.clearance_m), size=200):
        idx = np.array([flat // (w.shape[1] * w.shape[2]), (flat // w.shape[2]) % w.shape[1], flat % w.shape[2]])
        true = forest.clearance(w.node_position(idx))
        assert w.clearance_m[flat] == pytest.approx(min(true, cap), abs=1e-9)


def test_path_clearance_names_the_nearest_obstacle() -> None:
    scenario = load_scenario(worlds.city_blocks(5))
    checker = CollisionChecker(build_world(scenario))
    path = np.array([[0.5, 0.5, 2.0], [20.0, 9.0, 6.0], [45.0, 45.0, 28.0]])
    distance, segment, obstacle = checker.path_clearance(path)
    truth = [
        [segment_obstacle_distance(path[s], path[s + 1], o) for o in scenario.obstacles] for s in range(len(path) - 1)
    ]
    best = min(min(row) for row in truth)
    assert distance == pytest.approx(best, abs=1e-4)
    assert truth[segment][obstacle] == pytest.approx(distance, abs=1e-4)


@settings(max_examples=300, deadline=None)
@given(
    cu=st.floats(0.0, 3.0),
    cv=st.floats(0.0, 3.0),
    length=st.floats(0.05, 3.5),
    r=st.floats(0.05, 1.0),
    t=st.floats(0.0, 1.0),
    angle=st.floats(0.0, 2 * math.pi),
)
def test_clearance_proof_is_sound(cu: float, cv: float, length: float, r: float, t: float, angle: float) -> None:
    """Whenever the proof says free, no point at distance < r from the segment escapes both end balls."""
    if not clearance_proves_free(cu, cv, length, r):
        return
    # The point of the capsule most likely to escape: on the segment at parameter t, offset r sideways.
    q = np.array([t * length, r * 0.999 * math.cos(angle), r * 0.999 * math.sin(angle)])
    in_a = np.linalg.norm(q) < cu
    in_b = np.linalg.norm(q - np.array([length, 0.0, 0.0])) < cv
    assert in_a or in_b


@pytest.mark.parametrize("seed", [0, 1])
def test_broadphase_lists_every_obstacle_whose_grown_box_touches_the_cell(seed: int) -> None:
    """The CSR lists (built in one counts/cursor array) against a brute-force listing, in obstacle order."""
    rng = np.random.default_rng(seed)
    low = rng.uniform(-20.0, 20.0, size=(60, 3))
    aabbs = np.concatenate([low, low + rng.uniform(0.0, 6.0, size=(60, 3))], axis=1)
    origin, res, grow = np.array([-10.0, -12.0, -3.0]), 1.5, 0.4
    cells = np.array([14, 11, 9], dtype=np.int64)
    cell_start, cell_items = build_broadphase(origin, res, cells, aabbs, grow)
    lo = np.clip(np.floor((aabbs[:, :3] - grow - origin) / res), 0, cells - 1).astype(np.int64)
    hi = np.clip(np.floor((aabbs[:, 3:] + grow - origin) / res), 0, cells - 1).astype(np.int64)
    assert cell_start[0] == 0 and cell_start[-1] == len(cell_items)
    for i in range(cells[0]):
        for j in range(cells[1]):
            for k in range(cells[2]):
                c = (i * cells[1] + j) * cells[2] + k
                idx = np.array([i, j, k])
                expected = np.nonzero(np.all((lo <= idx) & (idx <= hi), axis=1))[0]
                np.testing.assert_array_equal(cell_items[cell_start[c] : cell_start[c + 1]], expected)


def test_broadphase_of_many_cells_lists_in_obstacle_order() -> None:
    """Above ``_LOCAL_ORDER_CELLS`` cells the broad phase fills its lists in an order of locality and sorts them
    back: the same lists, in obstacle order, as a listing of each obstacle's cells."""
    from planners.world_kernels import _LOCAL_ORDER_CELLS

    rng = np.random.default_rng(5)
    cells = np.array([130, 120, 70], dtype=np.int64)
    assert np.prod(cells) > _LOCAL_ORDER_CELLS
    origin, res, grow = np.zeros(3), 1.0, 0.5
    low = rng.uniform([0, 0, 0], [130, 120, 70], size=(400, 3))
    aabbs = np.concatenate([low, low + rng.uniform(0.0, 4.0, size=(400, 3))], axis=1)
    cell_start, cell_items = build_broadphase(origin, res, cells, aabbs, grow)
    lo = np.clip(np.floor((aabbs[:, :3] - grow - origin) / res), 0, cells - 1).astype(np.int64)
    hi = np.clip(np.floor((aabbs[:, 3:] + grow - origin) / res), 0, cells - 1).astype(np.int64)
    pairs = []
    for o in range(len(aabbs)):
        axes = [np.arange(lo[o, k], hi[o, k] + 1) for k in range(3)]
        i, j, k = np.meshgrid(*axes, indexing="ij")
        flat = ((i * cells[1] + j) * cells[2] + k).ravel()
        pairs.append(np.stack([flat, np.full(flat.shape, o)], axis=1))
    both = np.concatenate(pairs)
    both = both[np.lexsort((both[:, 1], both[:, 0]))]  # by cell, then by obstacle
    counts = np.bincount(both[:, 0], minlength=int(np.prod(cells)))
    np.testing.assert_array_equal(cell_start, np.concatenate([[0], np.cumsum(counts)]))
    np.testing.assert_array_equal(cell_items, both[:, 1])


def test_in_bounds_of_one_point_is_the_numpy_test() -> None:
    """``in_bounds`` compares a single point in Python floats: the same answers as the numpy comparison, at the
    bounds within 1e-9, just outside, and for nan."""
    checker = CollisionChecker(build_world(load_scenario(worlds.cylinder_forest(0))))
    w = checker.world
    rng = np.random.default_rng(3)
    lo, hi = w.lower_m, w.upper_m
    points = [rng.uniform(lo - 1.0, hi + 1.0) for _ in range(200)]
    points += [lo.copy(), hi.copy(), lo - 5e-10, hi + 5e-10, lo - 2e-9, hi + 2e-9, np.array([math.nan, 1.0, 1.0])]
    for p in points:
        want = bool(np.all(p >= lo - 1e-9) and np.all(p <= hi + 1e-9))
        assert checker.in_bounds(p) is want
