"""Tangent-circle smoothing: fillet geometry, and properties on random corners (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from msf_gcs import worlds
from planners import load_scenario
from planners.inflection import vertex_turns_deg
from planners.tangent_smoothing import SmoothParams, _fillet, _pieces, fillet_points, smooth_path
from planners.world import CollisionChecker, build_world


@pytest.fixture(scope="module")
def empty() -> CollisionChecker:
    doc = worlds.window_wall()
    doc["obstacles"] = []
    doc["vehicle"]["max_pitch_deg"] = 90.0
    return CollisionChecker(build_world(load_scenario(doc)))


def test_fillet_is_a_circle_tangent_to_both_legs() -> None:
    p0, p1, p2 = np.array([0.0, 0.0, 0.0]), np.array([4.0, 0.0, 0.0]), np.array([4.0, 4.0, 0.0])
    arc = fillet_points(p0, p1, p2, 1.0, 10.0)
    assert arc is not None
    np.testing.assert_allclose(arc[0], [3.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(arc[-1], [4.0, 1.0, 0.0], atol=1e-12)
    # 90 deg corner, tangent length 1: radius x tan(45 deg) = 1, centre at (3, 1).
    np.testing.assert_allclose(np.linalg.norm(arc[:, :2] - [3.0, 1.0], axis=1), 1.0, atol=1e-12)
    assert len(arc) == 10  # 9 chords of 10 deg


@settings(max_examples=150, deadline=None)
@given(
    turn_deg=st.floats(5.0, 170.0),
    climb=st.floats(-0.5, 0.5),
    azimuth=st.floats(0.0, 2 * math.pi),
    step=st.floats(2.0, 45.0),
)
def test_smoothing_keeps_end_points_and_limits_vertex_turns(
    empty: CollisionChecker, turn_deg: float, climb: float, azimuth: float, step: float
) -> None:
    corner = np.array([10.0, 10.0, 6.0])
    u_in = np.array([math.cos(azimuth), math.sin(azimuth), climb])
    heading = azimuth + math.radians(turn_deg)
    u_out = np.array([math.cos(heading), math.sin(heading), -climb])
    path = np.vstack([corner - 4 * u_in, corner, corner + 4 * u_out])
    smoothed = smooth_path(path, empty, SmoothParams(arc_step_deg=step))
    np.testing.assert_array_equal(smoothed[0], path[0])
    np.testing.assert_array_equal(smoothed[-1], path[-1])
    turns = vertex_turns_deg(smoothed)
    assert np.max(turns) <= step + 1e-6
    before = float(np.sum(vertex_turns_deg(path)))
    assert float(np.sum(turns)) == pytest.approx(before, abs=1e-6)  # smoothing keeps the total turn
    length = lambda p: float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))  # noqa: E731
    assert length(smoothed) <= length(path) + 1e-9


def test_smoothing_keeps_clearance_and_shrinks_near_obstacles() -> None:
    scenario = load_scenario(worlds.city_blocks(2))
    checker = CollisionChecker(build_world(scenario))
    from planners import plan

    result = plan(scenario, "msf-mtpo")
    smoothed = result.stages["smoothed"]
    clearance, _, _ = checker.path_clearance(smoothed)
    assert clearance >= checker.r_safe_m - 1e-9
    assert checker.check_path(smoothed)


def test_params_validate() -> None:
    with pytest.raises(ValueError, match="arc_step_deg"):
        SmoothParams(arc_step_deg=120.0)
    with pytest.raises(ValueError, match="lam"):
        SmoothParams(lam=float("nan"))
    with pytest.raises(ValueError, match="max_shrinks"):
        SmoothParams(max_shrinks=-1)


def test_level_turn_fillet_keeps_the_pitch_limit_where_the_planar_one_breaks_it() -> None:
    doc = worlds.window_wall()
    doc["obstacles"] = []
    doc["bounds"]["max"] = [40.0, 40.0, 20.0]
    doc["vehicle"]["max_pitch_deg"] = 20.0
    checker = CollisionChecker(build_world(load_scenario(doc)))
    # Legs climbing at 18 deg that turn by 60 deg: the planar fillet's middle chords climb at about 20.6 deg,
    # the level-turn fillet's at about 19.7 deg.
    climb = math.tan(math.radians(18.0))
    turn = math.radians(60.0)
    p0 = np.array([2.0, 2.0, 1.0])
    p1 = p0 + np.array([12.0, 0.0, 12.0 * climb])
    p2 = p1 + np.array([12.0 * math.cos(turn), 12.0 * math.sin(turn), 12.0 * climb])
    planar = fillet_points(p0, p1, p2, 2.0, 10.0)
    assert planar is not None
    d = np.diff(planar, axis=0)
    assert np.degrees(np.max(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))) > 20.0
    smoothed = smooth_path(np.vstack([p0, p1, p2]), checker, SmoothParams())
    assert len(smoothed) > 3  # a fillet was placed, not the corner kept
    d = np.diff(smoothed, axis=0)
    assert np.degrees(np.max(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))) <= 20.0 + 1e-9
    assert np.max(vertex_turns_deg(smoothed)) <= 10.5
    np.testing.assert_array_equal(smoothed[[0, -1]], [p0, p2])


def test_repeated_points_are_one_point(empty: CollisionChecker) -> None:
    """A polyline that repeats a point (a corner, an end) is smoothed as the one without the repeats: a zero-length
    leg made the level-turn fallback divide by zero (a re-plan of the avoider, avoid-bench)."""
    doc = worlds.window_wall()
    doc["obstacles"] = []
    doc["bounds"]["max"] = [40.0, 40.0, 20.0]
    doc["vehicle"]["max_pitch_deg"] = 20.0
    climbing = CollisionChecker(build_world(load_scenario(doc)))
    climb = math.tan(math.radians(18.0))
    p0 = np.array([2.0, 2.0, 1.0])
    p1 = p0 + np.array([12.0, 0.0, 12.0 * climb])
    p2 = p1 + np.array([6.0, 10.4, 12.0 * climb])  # turning 60 deg: the level-turn fallback (see above)
    for checker in (empty, climbing):
        distinct = smooth_path(np.vstack([p0, p1, p2]), checker, SmoothParams())
        for repeated in ([p0, p0, p1, p2], [p0, p1, p1, p1, p2], [p0, p1, p2, p2]):
            smoothed = smooth_path(np.vstack(repeated), checker, SmoothParams())
            assert np.all(np.isfinite(smoothed))
            np.testing.assert_array_equal(smoothed, distinct)


@pytest.fixture(scope="module")
def blocks() -> CollisionChecker:
    doc = worlds.city_blocks(2)
    doc["vehicle"]["max_pitch_deg"] = 25.0
    return CollisionChecker(build_world(load_scenario(doc)))


@settings(max_examples=120, deadline=None)
@given(
    points=st.lists(
        st.tuples(st.floats(1.0, 39.0), st.floats(1.0, 39.0), st.floats(1.0, 14.0)), min_size=3, max_size=7
    ),
    step=st.floats(2.0, 45.0),
    shrinks=st.integers(0, 6),
    scale=st.floats(0.2, 4.0),
)
def test_fillet_kernel_matches_the_python_fillets(
    blocks: CollisionChecker, points: list[tuple[float, float, float]], step: float, shrinks: int, scale: float
) -> None:
    """``smooth_kernel.planar_fillets`` (with the level-turn fallback) gives each corner the fillet of the
    Python reference ``_fillet``: the same choice, the same points to rounding."""
    path = np.array(points)
    if np.min(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 1e-3:
        return
    params = SmoothParams(arc_step_deg=step, max_shrinks=shrinks, scale_m=scale)
    fast = _pieces(path, blocks, params)
    reference = [_fillet(path[i - 1], path[i], path[i + 1], blocks, params) for i in range(1, len(path) - 1)]
    assert len(fast) == len(reference)
    for a, b in zip(fast, reference, strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
