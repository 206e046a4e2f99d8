"""Admission of hostile but well-formed scenarios: magnitudes, lattice limits, clipping and the wall-clock budget
(issue 13). The three reproductions of the issue are the first tests."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from planners import PlanStatus, load_scenario, plan
from planners.admission import LatticeLimits, admit, clip_obstacles, clip_packed, lattice_size
from planners.geometry import pack_obstacles
from planners.scenario import MAX_COORD_M, Box, Cylinder, Sphere
from planners.world import build_world


def _doc(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "format": "msf-scenario/1",
        "name": "hostile",
        "bounds": {"min": [0, 0, 0], "max": [20, 20, 10]},
        "start": [1, 1, 1],
        "goal": [19, 19, 5],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
        "obstacles": [{"type": "box", "min": [5, 5, 0], "max": [8, 8, 9]}],
    }
    doc.update(copy.deepcopy(changes))
    return doc


def test_a_box_corner_at_1e308_is_refused_at_the_field() -> None:
    doc = _doc(obstacles=[{"type": "box", "min": [5, 5, 0], "max": [8, 8, 1e308]}])
    with pytest.raises(ValueError, match=r"^obstacles\[0\]\.max\[2\]: must be at most 1e\+06 in magnitude"):
        load_scenario(doc)


def test_a_100_km_lattice_is_refused_with_its_size() -> None:
    scenario = load_scenario(_doc(bounds={"min": [0, 0, 0], "max": [100_000, 100_000, 100]}, obstacles=[]))
    with pytest.raises(ValueError) as info:
        plan(scenario)
    message = str(info.value)
    assert message.startswith("resolution_m: lattice 100000x100000x100 = 1.0e+12 nodes (110.0 TB) exceeds the limit")
    assert "max_lattice_nodes" in message and "\n" not in message


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"resolution_m": 1e-6}, r"^resolution_m: must be at least 0\.001 m, got 1e-06$"),
        ({"bounds": {"min": [0, 0, 0], "max": [1e12, 1e12, 10]}}, r"^bounds\.max\[0\]: must be at most 1e\+06"),
        ({"start": [1, -2e6, 1]}, r"^start\[1\]: must be at most 1e\+06"),
        ({"obstacles": [{"type": "sphere", "center": [5, 5, 5], "radius": 1e300}]}, r"^obstacles\[0\]\.radius:"),
        ({"vehicle": {"radius_m": 1e7}}, r"^vehicle\.radius_m: must be at most"),
        ({"resolution_m": 10**400}, r"^resolution_m: must be finite, got an integer of 401 digits$"),
    ],
)
def test_magnitudes_beyond_a_local_frame_are_refused(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        load_scenario(_doc(**changes))


def test_the_largest_coordinates_load() -> None:
    scenario = load_scenario(_doc(obstacles=[{"type": "box", "min": [5, 5, 0], "max": [8, 8, MAX_COORD_M]}]))
    assert scenario.obstacles[0] == Box(min_enu_m=(5, 5, 0), max_enu_m=(8, 8, MAX_COORD_M))


def test_lattice_limit_is_configurable_and_the_message_says_by_how_much() -> None:
    scenario = load_scenario(_doc())
    size = lattice_size(scenario)
    assert size.shape == (20, 20, 10) and size.nodes == 4000
    assert admit(scenario, LatticeLimits(max_nodes=4000)) == size
    with pytest.raises(
        ValueError, match=r"^resolution_m: lattice 20x20x10 = 4000 nodes \(441\.3 kB\) exceeds the limit of 3999 nodes"
    ):
        plan(scenario, max_lattice_nodes=3999)
    with pytest.raises(ValueError, match=r"^max_lattice_nodes: must be an integer >= 1"):
        plan(scenario, max_lattice_nodes=0)


def test_broad_phase_memory_counts_obstacles_listed_in_many_cells() -> None:
    """A thousand obstacles that each cover the whole lattice: few nodes, but every cell lists every obstacle."""
    boxes = [{"type": "box", "min": [-50, -50, -50 - i], "max": [70, 70, -4 - i]} for i in range(1000)]
    scenario = load_scenario(_doc(bounds={"min": [0, 0, 0], "max": [100, 100, 50]}, obstacles=boxes))
    size = lattice_size(scenario)
    assert size.items == 0  # all below the bounds by more than the margin: clipped away
    near = [{"type": "sphere", "center": [50, 50, -0.7], "radius": 60.0 + 0.001 * i} for i in range(1000)]
    crowded = load_scenario(
        _doc(bounds={"min": [0, 0, 0], "max": [100, 100, 50]}, obstacles=near, start=[1, 1, 49], goal=[99, 99, 49])
    )
    size = lattice_size(crowded)
    assert size.items > 1e8
    expected = r"^resolution_m: lattice 100x100x50 = 500000 nodes with 4\.8e\+08 broad-phase entries needs about 2\.0"
    with pytest.raises(ValueError, match=expected):
        admit(crowded, LatticeLimits(max_bytes=100 * 1024**2))


def test_obstacles_outside_the_bounds_are_dropped_or_clipped_before_the_kernels() -> None:
    far = {"type": "sphere", "center": [500, 500, 500], "radius": 3}
    sticking_out = {"type": "box", "min": [5, 5, 0], "max": [8, 8, 900_000]}
    scenario = load_scenario(_doc(obstacles=[far, sticking_out]))
    world = build_world(scenario)
    assert world.kinds.shape == (1,)
    assert np.all(world.aabbs[0, 3:] <= np.array([20, 20, 10]) + 5.0)
    reference = load_scenario(_doc())
    a, b = plan(scenario), plan(reference)
    assert a.status is PlanStatus.EXACT
    np.testing.assert_array_equal(a.path_enu_m, b.path_enu_m)


def test_clip_keeps_what_touches_the_box() -> None:
    low, high = np.zeros(3), np.full(3, 10.0)
    kept = clip_obstacles(
        (
            Box(min_enu_m=(-5, -5, -5), max_enu_m=(5, 5, 5)),
            Box(min_enu_m=(11, 0, 0), max_enu_m=(12, 1, 1)),
            Sphere(center_enu_m=(12, 5, 5), radius_m=2.5),
        ),
        low,
        high,
    )
    assert kept == (Box(min_enu_m=(0, 0, 0), max_enu_m=(5, 5, 5)), Sphere(center_enu_m=(12, 5, 5), radius_m=2.5))


def _enclosed_goal(n: int) -> dict[str, Any]:
    """An open n x n x n/2 lattice whose goal sits inside a closed shell: plain A* expands every node."""
    g = [n - 5, n - 5, 5]
    shell = []
    for axis in range(3):
        for side in (-1, 1):
            low = [g[k] - 3 for k in range(3)]
            high = [g[k] + 3 for k in range(3)]
            if side < 0:
                high[axis] = g[axis] - 2
            else:
                low[axis] = g[axis] + 2
            shell.append({"type": "box", "min": low, "max": high})
    return _doc(bounds={"min": [0, 0, 0], "max": [n, n, n // 2]}, goal=g, obstacles=shell)


def test_a_search_over_its_wall_clock_budget_ends_budget_exhausted() -> None:
    scenario = load_scenario(_enclosed_goal(80))
    unbounded = plan(scenario, "astar", refine_grid=False)
    assert unbounded.status is PlanStatus.NO_PATH and unbounded.expansions > 200_000
    bounded = plan(scenario, "astar", refine_grid=False, budget_s=0.01)
    assert bounded.status is PlanStatus.BUDGET_EXHAUSTED
    assert bounded.expansions < unbounded.expansions


def test_a_budget_that_suffices_gives_the_same_plan(scenario_dir: Any) -> None:
    scenario = load_scenario(scenario_dir / "paper-map4.json")
    free, timed = plan(scenario), plan(scenario, budget_s=600.0)
    assert timed.status is PlanStatus.EXACT
    np.testing.assert_array_equal(free.path_enu_m, timed.path_enu_m)
    assert free.expansions == timed.expansions


def test_budget_must_be_positive() -> None:
    with pytest.raises(ValueError, match=r"^budget_s: must be a number of seconds"):
        plan(load_scenario(_doc()), budget_s=0.0)


def test_refinement_lattices_over_the_limit_are_skipped() -> None:
    """No path on the base lattice; the half-resolution refinements (8x the nodes) exceed the limit and are skipped."""
    scenario = load_scenario(_enclosed_goal(20))
    limit = lattice_size(scenario, node_offset=0.0).nodes
    result = plan(scenario, max_lattice_nodes=limit)
    assert result.status is PlanStatus.NO_PATH
    assert result.grid["attempts"] == 2.0
    assert plan(scenario).grid["attempts"] == 4.0


def test_the_smallest_pitch_limit_keeps_the_links_and_moves_bounded() -> None:
    scenario = load_scenario(_doc(vehicle={"max_pitch_deg": 0.1}, obstacles=[], goal=[19, 19, 1]))
    result = plan(scenario, "astar")
    assert result.status is PlanStatus.EXACT


@pytest.mark.parametrize(
    ("vehicle", "message"),
    [
        ({"max_pitch_deg": 5e-324}, r"^vehicle\.max_pitch_deg: must be in \[0\.1, 90\] degrees, got 4\.94066e-324$"),
        ({"max_turn_deg": 1e-9}, r"^vehicle\.max_turn_deg: must be in \[1, 180\] degrees, got 1e-09$"),
    ],
)
def test_angle_limits_too_small_to_plan_are_refused(vehicle: dict[str, float], message: str) -> None:
    """A pitch limit of 5e-324 deg made a division by zero; a turn limit of 1e-9 deg billions of arc chords."""
    with pytest.raises(ValueError, match=message):
        load_scenario(_doc(vehicle=vehicle))


def test_climb_moves_stay_within_int64_for_any_pitch() -> None:
    from planners.neighbourhood import move_set

    moves = move_set(26, 1e-300)
    assert np.abs(moves).max() == 2**31


def test_metrics_of_a_path_of_a_thousand_km_resample_at_most_1e5_points(monkeypatch: pytest.MonkeyPatch) -> None:
    """At 0.1 m a 1.1e6 m path took 1.1e7 points and 7 s to measure (found by benchmarks/planner_fuzz.py)."""
    from planners import metrics
    from planners.world import CollisionChecker

    sizes: list[int] = []
    resample = metrics.resample_by_arc_length

    def counted(path: Any, step_m: float) -> Any:
        out = resample(path, step_m)
        sizes.append(len(out))
        return out

    monkeypatch.setattr(metrics, "resample_by_arc_length", counted)
    scenario = load_scenario(
        _doc(bounds={"min": [0, 0, -1e6], "max": [1000, 1000, 1e6]}, resolution_m=1000.0, obstacles=[])
    )
    checker = CollisionChecker(build_world(scenario))
    path = np.array([[0.0, 0.0, -1e6], [500.0, 500.0, 1e5], [1000.0, 1000.0, 1e6]])
    measured = metrics.measure_path(path, path, checker)
    assert sizes == [100_001]
    assert measured.length_m == pytest.approx(2e6, rel=1e-3)
    short = np.array([[1.0, 1.0, 1.0], [5.0, 1.0, 1.0]])
    metrics.measure_path(short, short, checker)
    assert sizes[-1] == 41  # 0.1 m below 10 km, as before


def _serpentine(walls: int) -> dict[str, Any]:
    """A corridor folded by ``walls`` thin walls: the path turns twice at each, so the DP's candidates grow
    with the walls and its O(n^3) work with their cube."""
    boxes = []
    for k in range(walls):
        x = 2 * k + 1.5
        low_y, high_y = (-1.0, 18.5) if k % 2 == 0 else (1.5, 21.0)
        boxes.append({"type": "box", "min": [x, low_y, -1], "max": [x + 0.01, high_y, 3]})
    return _doc(
        bounds={"min": [0, 0, 0], "max": [2 * walls + 2, 20, 2]},
        resolution_m=0.5,
        start=[0.5, 0.5, 1],
        goal=[2 * walls + 1.5, 0.5, 1],
        vehicle={"radius_m": 0.1, "safety_margin_m": 0.1},
        obstacles=boxes,
    )


def test_a_path_with_thousands_of_corners_is_pruned_greedily_not_by_the_cubic_dp() -> None:
    """800 walls took the DP 67 s of a 60 s budget; above 1000 candidates the greedy rule prunes instead."""
    from planners.inflection import PruneParams
    from planners.pipeline import _MAX_DP_CANDIDATES, _affordable

    scenario = load_scenario(_serpentine(300))
    result = plan(scenario, budget_s=120.0)
    assert result.status is PlanStatus.EXACT
    raw = result.stages["search"]
    assert _affordable(raw, PruneParams()).method == "greedy"
    assert len(result.waypoints_enu_m) == 2 * 300 + 1 < _MAX_DP_CANDIDATES
    short = plan(load_scenario(_serpentine(20)))
    assert _affordable(short.stages["search"], PruneParams()).method == "dp"


def test_clip_packed_is_packing_the_clipped_obstacles() -> None:
    obstacles = (
        Box(min_enu_m=(-5, -5, -5), max_enu_m=(5, 5, 5)),
        Box(min_enu_m=(11, 0, 0), max_enu_m=(12, 1, 1)),
        Box(min_enu_m=(2, 3, 4), max_enu_m=(3, 4, 20)),
        Sphere(center_enu_m=(12, 5, 5), radius_m=2.5),
        Sphere(center_enu_m=(-9, 5, 5), radius_m=2.5),
        Cylinder(center_en_m=(5, -1.5), radius_m=2.0, z_min_m=-3.0, z_max_m=30.0),
    )
    low, high = np.zeros(3), np.full(3, 10.0)
    expected = pack_obstacles(clip_obstacles(obstacles, low, high))
    got = clip_packed(*pack_obstacles(obstacles), low, high)
    for e, g in zip(expected, got, strict=True):
        assert e.dtype == g.dtype and g.flags.c_contiguous
        np.testing.assert_array_equal(e, g)
    empty = clip_packed(*pack_obstacles(obstacles), np.full(3, 100.0), np.full(3, 110.0))
    assert [a.shape for a in empty] == [(0,), (0, 6), (0, 6)]


def test_lattice_sizes_are_kept_per_scenario_and_lattice() -> None:
    """The cache answers the same size for the same scenario object, and recomputes for another lattice or for an
    equal-looking scenario with other obstacles (it is keyed by identity, never by a reused id)."""
    from planners import admission

    scenario = load_scenario(_doc())
    first = lattice_size(scenario)
    assert lattice_size(scenario) is first
    assert lattice_size(scenario, scenario.resolution_m, 0.0) == admission._lattice_size(
        scenario, scenario.resolution_m, 0.0
    )
    grown = copy.deepcopy(_doc())
    grown["obstacles"].append({"type": "box", "min": [10, 2, 0], "max": [14, 16, 9]})
    other = load_scenario(grown)
    assert lattice_size(other).items > first.items
    assert lattice_size(other) == admission._lattice_size(other, other.resolution_m, 0.5)
