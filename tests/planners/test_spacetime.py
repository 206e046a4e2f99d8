"""The space-time certifier: lattice moves within the limits, conservative swept checks, solvable cases found
(and their trajectories re-checked independently by dense sampling), unsolvable cases refused."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from planners import Scenario, load_scenario
from planners.dynamic import positions_enu_m
from planners.spacetime import CertificateStatus, SpaceTimeParams, certify, lattice_moves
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


def _recheck(scenario: Scenario, path: np.ndarray, times: np.ndarray) -> None:
    """Independent check of a certificate: 1 ms samples of the piecewise-linear trajectory against the true
    motions, exact static clearance of every segment, speed and climb angle of every step."""
    v = scenario.vehicle
    steps = np.diff(path, axis=0)
    durations = np.diff(times)
    assert np.all(durations > 0)
    speeds = np.linalg.norm(steps, axis=1) / durations
    assert speeds.max() <= v.max_speed_mps + 1e-9
    horizontal = np.hypot(steps[:, 0], steps[:, 1])
    assert np.all(np.abs(steps[:, 2]) <= math.tan(math.radians(v.max_pitch_deg)) * horizontal + 1e-9)
    checker = CollisionChecker(build_world(scenario))
    assert checker.path_clearance(path)[0] >= v.r_safe_m - 1e-9
    if scenario.dynamic_obstacles:
        t = np.arange(times[0], times[-1], 0.001)
        own = np.stack([np.interp(t, times, path[:, a]) for a in range(3)], axis=1)
        centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], t)
        radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
        gaps = np.linalg.norm(centres - own[:, None, :], axis=2) - radii
        assert gaps.min() >= v.r_safe_m - 1e-9


def test_lattice_moves_respect_speed_and_pitch() -> None:
    moves = lattice_moves(0.5, 0.25, 5.0, 45.0)
    lengths = 0.5 * np.linalg.norm(moves, axis=1)
    assert lengths.max() <= 5.0 * 0.25 + 1e-9 and (0, 0, 0) in {tuple(m) for m in moves}
    assert np.all(np.abs(moves[:, 2]) <= np.hypot(moves[:, 0], moves[:, 1]) + 1e-9)
    assert len(moves) == 61  # the 81 vectors with |d|^2 <= 6, less 20 that climb steeper than 45 deg
    assert len(lattice_moves(0.5, 0.25, 2.0, 90.0)) == 7  # hover and the six axis moves at 2 m/s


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
    _recheck(scenario, cert.path_enu_m, cert.times_s)
    slow = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=30.0, max_speed_mps=3.0))
    assert slow.found and slow.duration_s >= cert.duration_s
    speeds = np.linalg.norm(np.diff(slow.path_enu_m, axis=0), axis=1) / np.diff(slow.times_s)
    assert speeds.max() <= 3.0 + 1e-9
    _recheck(scenario, slow.path_enu_m, slow.times_s)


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
    _recheck(scenario, cert.path_enu_m, cert.times_s)
    short = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=5.0))
    assert short.status is CertificateStatus.NO_PATH and not short.found and math.isinf(short.duration_s)


def test_a_goal_occupied_for_ever_is_not_certified() -> None:
    sitter = {"id": "s", "radius_m": 1.0, "motion": {"type": "waypoints", "points": [[9, 5, 2]], "speed_mps": 1.0}}
    scenario = _world((10, 10, 4), [1, 5, 2], [9, 5, 2], dynamic_obstacles=[sitter])
    cert = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0))
    assert cert.status is CertificateStatus.NO_PATH
    budget = certify(scenario, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0, max_expansions=50))
    assert budget.status is CertificateStatus.BUDGET
    at_start = {"id": "a", "radius_m": 1.0, "motion": {"type": "waypoints", "points": [[1, 5, 2]], "speed_mps": 1.0}}
    blocked = _world((10, 10, 4), [1, 5, 2], [9, 5, 2], dynamic_obstacles=[at_start])
    assert certify(blocked, depart_s=0.0, params=SpaceTimeParams(time_limit_s=10.0)).status is CertificateStatus.INVALID


def test_static_walls_and_goal_off_the_lattice() -> None:
    wall = [{"type": "box", "min": [6, 0, 0], "max": [7, 7.3, 4]}]  # the way round is a 2.7 m gap at y > 7.3
    scenario = _world((14, 10, 4), [1.13, 2.07, 1.9], [12.71, 2.33, 2.2], obstacles=wall)
    cert = certify(scenario, depart_s=3.0, params=SpaceTimeParams(time_limit_s=30.0))
    assert cert.found and cert.times_s[0] == 3.0
    np.testing.assert_allclose(cert.path_enu_m[-1], [12.71, 2.33, 2.2])
    assert cert.path_enu_m[:, 1].max() > 7.3 + 0.5  # through the gap
    _recheck(scenario, cert.path_enu_m, cert.times_s)
    with pytest.raises(ValueError, match="depart_s"):
        certify(scenario, depart_s=-1.0, params=SpaceTimeParams(time_limit_s=1.0))
    with pytest.raises(ValueError, match="weight"):
        SpaceTimeParams(time_limit_s=1.0, weight=0.5)
