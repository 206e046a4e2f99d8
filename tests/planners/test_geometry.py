"""Exact distances: closed-form and convex-search kernels agree with python-fcl on random cases."""

from __future__ import annotations

import numpy as np
import pytest

from planners import Box, Cylinder, Sphere
from planners.geometry import pack_obstacles, point_distance, segment_distance
from tests.planners.fcl_oracle import segment_obstacle_distance


def _random_obstacle(rng: np.random.Generator) -> Box | Cylinder | Sphere:
    kind = rng.integers(3)
    c = rng.uniform(-2, 2, size=3)
    if kind == 0:
        half = rng.uniform(0.2, 2.0, size=3)
        return Box(min_enu_m=tuple(c - half), max_enu_m=tuple(c + half))
    if kind == 1:
        return Cylinder(
            center_en_m=(c[0], c[1]), radius_m=rng.uniform(0.2, 2.0), z_min_m=c[2] - 1.5, z_max_m=c[2] + 1.0
        )
    return Sphere(center_enu_m=tuple(c), radius_m=rng.uniform(0.2, 2.0))


def test_segment_distance_matches_fcl_on_random_cases() -> None:
    rng = np.random.default_rng(7)
    scratch = np.empty(8)
    checked = 0
    for _ in range(600):
        o = _random_obstacle(rng)
        kinds, params, _ = pack_obstacles((o,))
        a, b = rng.uniform(-6, 6, size=3), rng.uniform(-6, 6, size=3)
        ours = segment_distance(a, b, int(kinds[0]), params, 0, scratch)
        theirs = segment_obstacle_distance(a, b, o)
        if theirs > 1e-3:
            # fcl's GJK on cylinders is within ~3e-5 m of the true distance (checked against dense sampling).
            assert ours == pytest.approx(theirs, abs=1e-4)
            checked += 1
        else:
            assert ours < 1e-3
    assert checked > 300


def test_box_corner_clip_is_seen() -> None:
    """A segment that clips a box corner between two far-apart samples is not free."""
    box = Box(min_enu_m=(0.0, 0.0, 0.0), max_enu_m=(1.0, 1.0, 1.0))
    kinds, params, _ = pack_obstacles((box,))
    a, b = np.array([-1.0, 0.8, 0.5]), np.array([0.8, -1.0, 0.5])
    d = segment_distance(a, b, int(kinds[0]), params, 0, np.empty(8))
    # The line x + y = -0.2 passes the box's vertical edge at the origin at 0.2 / sqrt(2); both ends are ~1 m off.
    assert d == pytest.approx(0.2 / np.sqrt(2.0), abs=1e-12)
    assert d == pytest.approx(segment_obstacle_distance(a, b, box), abs=1e-6)


def test_point_distance_is_zero_inside_and_exact_outside() -> None:
    sphere = Sphere(center_enu_m=(0.0, 0.0, 0.0), radius_m=1.0)
    cylinder = Cylinder(center_en_m=(0.0, 0.0), radius_m=1.0, z_min_m=0.0, z_max_m=2.0)
    kinds, params, _ = pack_obstacles((sphere, cylinder))
    assert point_distance(0.2, 0.1, 0.0, int(kinds[0]), params, 0) == 0.0
    assert point_distance(3.0, 0.0, 0.0, int(kinds[0]), params, 0) == pytest.approx(2.0)
    assert point_distance(0.0, 0.0, 5.0, int(kinds[1]), params, 1) == pytest.approx(3.0)
    assert point_distance(4.0, 0.0, 5.0, int(kinds[1]), params, 1) == pytest.approx(np.hypot(3.0, 3.0))
