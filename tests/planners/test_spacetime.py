"""The space-time certifier: lattice velocities and their successors within every limit, the smoothed
trajectory, conservative swept checks, solvable cases found (and their trajectories re-checked independently by
dense sampling, limits included), unsolvable cases refused."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from planners import Scenario, VehicleLimits, load_scenario
from planners.dynamic import positions_enu_m
from planners.spacetime import CertificateStatus, SpaceTimeParams, certify, smoothed_states, velocity_set
from planners.spacetime_kernels import step_distance
from planners.world import CollisionChecker, build_world


def _world(size: tuple[float, float, float], start: list[float], goal: list[float], **extra: Any) -> Scenario:
    return load_scenario(
        {
            "format": "msf-scenario/1",
            "bounds": {"min": [0, 0, 0], "max": list(size)},
            "start": start,
            "goal": goal,
            "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0},
            **extra,
        }
    )


def _recheck(scenario: Scenario, cert: Any) -> None:
    """Independent check of a certificate: the smoothed trajectory sampled every 1 ms against the true motions,
    exact static clearance, and every limit of the vehicle (speed, acceleration, course rate, climb angle)."""
    v = scenario.vehicle
    t = np.arange(max(cert.depart_s - 0.2, 0.0), cert.arrival_s + 0.2, 0.001)
    pos, vel = cert.states(t)
    waiting, arrived = t <= cert.depart_s, t >= cert.arrival_s
    np.testing.assert_allclose(pos[waiting], np.broadcast_to(scenario.start_enu_m, pos[waiting].shape))
    np.testing.assert_allclose(pos[arrived], np.broadcast_to(scenario.goal_enu_m, pos[arrived].shape), atol=1e-9)
    assert np.all(np.linalg.norm(vel[arrived], axis=1) < 1e-9)
    assert np.linalg.norm(vel, axis=1).max() <= v.max_speed_mps + 1e-9
    accel = np.linalg.norm(np.diff(vel, axis=0), axis=1) / 0.001
    assert accel.max() <= v.max_accel_mps2 + 1e-6
    horizontal = np.hypot(vel[:, 0], vel[:, 1])
    assert np.all(np.abs(vel[:, 2]) <= math.tan(math.radians(v.max_pitch_deg)) * horizontal + 1e-9)
    moving = (horizontal[1:] > 1e-3) & (horizontal[:-1] > 1e-3)
    course = np.arctan2(vel[:, 1], vel[:, 0])
    turn = np.abs((np.diff(course) + math.pi) % (2 * math.pi) - math.pi)[moving] / 0.001
    assert turn.max(initial=0.0) <= math.radians(v.max_yaw_rate_dps) * (1 + 1e-6)
    checker = CollisionChecker(build_world(scenario))
    assert checker.path_clearance(pos[::10])[0] >= v.r_safe_m - 1e-9
    if scenario.dynamic_obstacles:
        centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], t)
        radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
        gaps = np.linalg.norm(centres - pos[:, None, :], axis=2) - radii
        assert gaps.min() >= v.r_safe_m - 1e-9
        assert cert.min_dynamic_m >= v.r_safe_m
    limits = {
        "max_speed_mps": v.max_speed_mps,
        "max_accel_mps2": v.max_accel_mps2,
        "max_course_rate_dps": v.max_yaw_rate_dps,
        "max_pitch_deg": v.max_pitch_deg,
    }
    for name, limit in limits.items():
        assert cert.limits[name] <= limit + 1e-6, name


def test_velocity_set_respects_every_limit() -> None:
    vehicle = VehicleLimits()  # 5 m/s, 3 m/s^2, 90 deg/s, 45 deg
    vs = velocity_set(vehicle, 0.5, 0.5)  # 1 m/s per cell and step
    speeds = np.linalg.norm(vs.cells, axis=1)
    assert speeds.max() <= 5.0 + 1e-9 and tuple(vs.cells[vs.zero]) == (0, 0, 0)
    assert np.all(np.abs(vs.cells[:, 2]) <= np.hypot(vs.cells[:, 0], vs.cells[:, 1]) + 1e-9)
    u = np.linspace(0.0, 1.0, 201)[:, None]
    for i, row in enumerate(vs.successors):
        for j in row[row >= 0]:
            assert np.linalg.norm(vs.cells[j] - vs.cells[i]) <= 3.0 * 0.5 + 1e-9  # |dv| <= a_max dt
            h1, h2 = vs.cells[i, :2].astype(float), vs.cells[j, :2].astype(float)
            ramp = h1 + u * (h2 - h1)
            if np.all(np.linalg.norm(ramp, axis=1) > 1e-9):
                course = np.unwrap(np.arctan2(ramp[:, 1], ramp[:, 0]))
                assert np.abs(np.diff(course)).max() * 200 / 0.5 <= math.radians(90.0) * 1.01
    start = vs.successors[vs.zero]
    assert len(start[start >= 0]) == 19 - 2  # |dv| <= 1.5 cells: 19 changes, less straight up and down (pitch)
    slow = velocity_set(VehicleLimits(max_yaw_rate_dps=10.0), 0.5, 0.5)
    east = int(np.flatnonzero((slow.cells == [2, 0, 0]).all(axis=1))[0])
    assert not any(tuple(slow.cells[j]) == (2, 1, 0) for j in slow.successors[east] if j >= 0)  # 26.6 deg > 5
    assert any(tuple(vs.cells[j]) == (2, 1, 0) for j in vs.successors[east] if j >= 0)  # at 90 deg/s it may
    with pytest.raises(ValueError, match="dt_s"):
        velocity_set(vehicle, 0.5, 0.25)  # a 0.25 s step cannot change the velocity by one cell per step


def test_smoothed_trajectory_of_a_corner() -> None:
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    times = np.array([0.0, 1.0, 2.0])
    pos, vel = smoothed_states(path, times, np.array([-1.0, 1.0, 3.0]), 1.0)
    np.testing.assert_allclose(pos[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(pos[1], [1.0 - 1.0 / 8.0, 1.0 / 8.0, 0.0])  # the corner cut by |dv| dt / 8
    np.testing.assert_allclose(pos[2], [1.0, 1.0, 0.0])
    np.testing.assert_allclose(vel[1], [0.5, 0.5, 0.0])


def test_swept_step_check_catches_what_samples_miss() -> None:
    q = np.array([[[-1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]]])  # crosses the hovering vehicle between the samples
    assert step_distance(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, q, q[1:], 0, 0, np.array([2.0])) == pytest.approx(0.0)
    back = np.array([[[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]]])  # same place at both ends, may move 0.8 m meanwhile
    bound = step_distance(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, back, back[1:], 0, 0, np.array([0.8]))
    assert bound == pytest.approx(1.0 - 0.4)  # it may have come 0.4 m closer half-way
    straight = np.array([[[1.0, 0.0, 0.0]], [[1.0, 0.8, 0.0]]])  # moved its full reach: exactly on the chord
    assert step_distance(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, straight, straight[1:], 0, 0, np.array([0.8])) == pytest.approx(
        1.0
    )


def test_crossers_on_the_straight_line_are_avoided() -> None:
    line = {"type": "line", "velocity_mps": [0.0, 1.0, 0.0]}
    crossers = [
        {"id": f"c{k}", "radius_m": 0.5, "motion": {**line, "start": [4.0 + 3 * k, 0.6, 2.0]}} for k in range(4)
    ]
    scenario = _world((20, 10, 4), [1, 5, 2], [19, 5, 2], dynamic_obstacles=crossers)
    cert = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=30.0))
    assert cert.status is CertificateStatus.FOUND
    np.testing.assert_allclose(cert.path_enu_m[[0, -1]], [[1, 5, 2], [19, 5, 2]])
    assert cert.min_dynamic_m >= scenario.vehicle.r_safe_m and cert.duration_s <= 30.0
    _recheck(scenario, cert)
    slow = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=30.0, max_speed_mps=3.0))
    assert slow.found and slow.duration_s >= cert.duration_s
    assert slow.limits["max_speed_mps"] <= 3.0 + 1e-9
    _recheck(scenario, slow)


def test_waiting_for_a_blocker_in_a_narrow_corridor() -> None:
    # a 2 x 2 m corridor (the bounds); a 1 m sphere fills it for 6 s, then rises out through the ceiling
    blocker = {
        "id": "b",
        "radius_m": 1.0,
        "motion": {
            "type": "waypoints",
            "points": [[8, 1, 1], [8, 1, 12]],
            "speed_mps": 2.0,
            "dwell_s": [6.0, 0.0],
        },
    }
    scenario = _world((16, 2, 2), [1, 1, 1], [15, 1, 1], dynamic_obstacles=[blocker])
    cert = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=20.0))
    assert cert.status is CertificateStatus.FOUND
    passed = float(np.interp(8.0, cert.path_enu_m[:, 0], cert.times_s))
    assert passed >= 6.0  # not before the blocker has left
    _recheck(scenario, cert)
    short = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=5.0))
    assert short.status is CertificateStatus.NO_PATH and not short.found and math.isinf(short.duration_s)


def test_a_goal_occupied_for_ever_is_not_certified() -> None:
    sitter = {"id": "s", "radius_m": 1.0, "motion": {"type": "waypoints", "points": [[9, 5, 2]], "speed_mps": 1.0}}
    scenario = _world((10, 10, 4), [1, 5, 2], [9, 5, 2], dynamic_obstacles=[sitter])
    cert = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0, max_speed_mps=1.0))
    assert cert.status is CertificateStatus.NO_PATH  # (1 m/s: few velocities, the search space is exhausted)
    budget = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0, max_expansions=50))
    assert budget.status is CertificateStatus.BUDGET
    at_start = {"id": "a", "radius_m": 1.0, "motion": {"type": "waypoints", "points": [[1, 5, 2]], "speed_mps": 1.0}}
    blocked = _world((10, 10, 4), [1, 5, 2], [9, 5, 2], dynamic_obstacles=[at_start])
    assert certify(blocked, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0)).status is CertificateStatus.INVALID


def test_static_walls_and_goal_off_the_lattice() -> None:
    wall = [{"type": "box", "min": [6, 0, 0], "max": [7, 7.3, 4]}]  # the way round is a 2.7 m gap at y > 7.3
    scenario = _world((14, 10, 4), [1.13, 2.07, 1.9], [12.71, 2.33, 2.2], obstacles=wall)
    cert = certify(scenario, depart_s=3.0, params=SpaceTimeParams(time_limit_s=30.0))
    assert cert.found and cert.depart_s == 3.0 and cert.times_s[0] == 3.25
    np.testing.assert_allclose(cert.path_enu_m[-1], [12.71, 2.33, 2.2])
    assert cert.path_enu_m[:, 1].max() > 7.3 + 0.5  # through the gap
    _recheck(scenario, cert)
    with pytest.raises(ValueError, match="depart_s"):
        certify(scenario, depart_s=-1.0, params=SpaceTimeParams(time_limit_s=1.0))
    with pytest.raises(ValueError, match="weight"):
        SpaceTimeParams(time_limit_s=1.0, weight=0.5)
