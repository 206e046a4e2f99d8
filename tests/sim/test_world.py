"""Exact distances and the moving obstacles' motion, against the format's definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.world import World

from .helpers import scenario


def _reference_position(
    center: tuple[float, float, float], radius: float, low: float, high: float, seed: int, t: float
) -> np.ndarray:
    """The definition in scenarios/README.md, literally: a fresh generator per query."""
    whole = math.floor(t)
    speeds = np.random.default_rng(seed).uniform(low, high, size=whole + 1)
    arc = float(np.sum(speeds[:whole]) + speeds[whole] * (t - whole))
    phase = arc / radius
    return np.array([center[0] + radius * math.cos(phase), center[1] + radius * math.sin(phase), center[2]])


@pytest.mark.parametrize("t", [0.0, 0.3, 1.0, 1.7, 12.25, 63.9, 64.0, 200.5])
def test_dynamic_position_matches_definition(t: float) -> None:
    world = World(scenario("paper-dynamic"))
    for track in world.tracks:
        m = track.spec.motion
        expected = _reference_position(m.center_enu_m, m.radius_m, m.speed_low_mps, m.speed_high_mps, m.seed, t)
        np.testing.assert_allclose(track.position_enu_m(t), expected, atol=1e-12)


def test_dynamic_starts_at_phase_zero_and_velocity_is_tangent() -> None:
    track = World(scenario("paper-dynamic")).tracks[0]
    np.testing.assert_allclose(
        track.position_enu_m(0.0),
        np.array(track.spec.motion.center_enu_m) + np.array([track.spec.motion.radius_m, 0, 0]),
    )
    t, h = 5.5, 1e-6
    numeric = (track.position_enu_m(t + h) - track.position_enu_m(t - h)) / (2 * h)
    np.testing.assert_allclose(track.velocity_enu_mps(t), numeric, atol=1e-5)


def test_static_distances_exact() -> None:
    world = World(scenario("paper-map1"))
    sc = world.scenario
    box = sc.boxes[0]  # [4,5,0]-[7,8,12]
    assert box.min_enu_m == (4, 5, 0)
    d = world.static_distances_m(np.array([2.0, 6.0, 3.0]))
    assert d[0] == pytest.approx(2.0)
    assert world.static_distances_m(np.array([5.0, 6.0, 3.0]))[0] == 0.0
    assert world.static_distances_m(np.array([1.0, 1.0, 15.0]))[0] == pytest.approx(math.sqrt(9 + 16 + 9))
    cyl = sc.cylinders[0]
    k = len(sc.boxes)
    p = np.array([cyl.center_en_m[0] + cyl.radius_m + 3.0, cyl.center_en_m[1], cyl.z_max_m + 4.0])
    assert world.static_distances_m(p)[k] == pytest.approx(5.0)
    sph = sc.spheres[0]
    p = np.array(sph.center_enu_m) + np.array([0, 0, sph.radius_m + 1.25])
    assert world.static_distances_m(p)[k + len(sc.cylinders)] == pytest.approx(1.25)


def test_bounds_check() -> None:
    world = World(scenario("paper-map1"))
    assert world.inside_bounds(np.array([1.0, 1.0, 0.0]))
    assert not world.inside_bounds(np.array([-0.1, 1.0, 1.0]))
    assert not world.inside_bounds(np.array([1.0, 1.0, 20.1]))
