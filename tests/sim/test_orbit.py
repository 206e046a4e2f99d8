"""DO_ORBIT (``sim.orbit``): parameter resolution, the speed cap, and the flight at the message level, every step
checked against the vehicle limits (ground truth, not telemetry)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from sim import orbit as ob
from sim.autopilot import Autopilot
from sim.modes import Mode, mode_from_custom
from sim.vehicle import VehicleParams

from .helpers import Gcs, airborne, command_ack, of_type, run_checked, scenario

SC = replace(scenario("paper-map1"), boxes=(), cylinders=(), spheres=())  # 20 m bounds, spawn (2, 2)
PARAMS = VehicleParams.from_limits(SC.limits)  # 5 m/s, 3 m/s^2, 90 deg/s
CENTER_ENU = (10.0, 10.0)


def _request(radius: float = math.nan, speed: float = math.nan, yaw: float = math.nan) -> ob.OrbitRequest:
    return ob.OrbitRequest(radius_m=radius, speed_mps=speed, yaw_behaviour=yaw, center_ne_m=None, down_m=None)


def _make(request: ob.OrbitRequest, current: ob.Orbit | None = None) -> ob.Orbit:
    return ob.make_orbit(
        request,
        current=current,
        pos_ned_m=np.array([1.0, 2.0, -3.0]),
        yaw_rad=0.5,
        default_yaw_behaviour=0,
        max_radius_m=50.0,
        params=PARAMS,
    )


def test_speed_cap_is_the_tightest_of_course_rate_centripetal_and_speed_limits() -> None:
    assert ob.max_orbit_speed_mps(1.0, PARAMS) == pytest.approx(0.9 * math.pi / 2)  # course rate v / r
    assert ob.max_orbit_speed_mps(3.0, PARAMS) == pytest.approx(math.sqrt(0.8 * 3.0 * 3.0))  # v^2 / r
    assert ob.max_orbit_speed_mps(100.0, PARAMS) == pytest.approx(0.95 * 5.0)


def test_unset_parameters_come_from_the_current_orbit_or_px4_defaults() -> None:
    first = _make(_request())
    assert (first.radius_m, first.clockwise, first.speed_mps, first.yaw_behaviour) == (1.0, True, 1.0, 0)
    assert first.center_ne_m == (1.0, 2.0) and first.down_m == -3.0 and first.initial_yaw_rad == 0.5
    ccw = _make(_request(radius=-4.0, speed=9.0, yaw=3.0))
    assert not ccw.clockwise and ccw.signed_radius_m == -4.0 and ccw.yaw_behaviour == 3
    assert ccw.requested_speed_mps == 9.0 and ccw.speed_mps == pytest.approx(math.sqrt(0.8 * 3.0 * 4.0))
    kept = _make(_request(speed=1.5), current=ccw)
    assert (kept.radius_m, kept.clockwise, kept.yaw_behaviour, kept.speed_mps) == (4.0, False, 3, 1.5)
    assert _make(_request(radius=0.2)).radius_m == 1.0 and _make(_request(radius=80.0)).radius_m == 50.0
    for bad in (_request(radius=0.0), _request(speed=-1.0), _request(yaw=7.0)):
        with pytest.raises(ValueError, match="param"):
            _make(bad)


def test_orbit_mode_is_px4s_posctl_orbit() -> None:
    assert Mode.ORBIT.custom_mode == 3 << 16 | 1 << 24
    assert mode_from_custom(3, 1) == Mode.ORBIT and mode_from_custom(3, 0) == Mode.POSCTL
    assert mode_from_custom(3, 9) == Mode.POSCTL and mode_from_custom(6, 2) == Mode.OFFBOARD


def _orbit_command(ap: Autopilot, gcs: Gcs, radius: float, speed: float, yaw: float, alt_rel_m: float) -> Any:
    lat, lon, _ = ap.frames.enu_to_geodetic((*CENTER_ENU, 0.0))
    alt = SC.home.alt_amsl_m + alt_rel_m  # AMSL, in frame 3, as MAVSDK 4.1 sends it
    msg = gcs.command_int(1, 1, 3, 34, 0, 0, radius, speed, yaw, math.nan, round(lat * 1e7), round(lon * 1e7), alt)
    return of_type(ap.on_message(msg, ap.t_s), "COMMAND_ACK")[0]


def _fly(ap: Autopilot, seconds: float) -> tuple[list[tuple[float, float, float, float]], list[Any]]:
    """(t, radius error, yaw error from facing the centre, down) per step while circling; ORBIT_EXECUTION_STATUS."""
    assert ap.orbit is not None
    center = np.asarray(ap.frames.enu_to_ned((*CENTER_ENU, 0.0))[:2])
    samples, statuses = [], []
    end = ap.t_s + seconds
    while ap.t_s < end:
        statuses += of_type(run_checked(ap, ap.dt_s), "ORBIT_EXECUTION_STATUS")
        if ap.orbit.circling:
            offset = center - np.asarray(ap.state.pos_ned_m[:2])
            facing = (ap.state.yaw_rad - math.atan2(offset[1], offset[0]) + math.pi) % (2 * math.pi) - math.pi
            samples.append((ap.t_s, ap.orbit.radius_error_m(ap.pos()), facing, ap.state.pos_ned_m[2]))
    return samples, statuses


def test_orbit_is_flown_within_the_limits_and_keeps_its_radius() -> None:
    ap, gcs = airborne(SC, altitude_m=4.0)
    ack = _orbit_command(ap, gcs, 3.0, 10.0, 0.0, 6.0)  # 10 m/s asked: capped at sqrt(0.8 * 3 * 3) = 2.68 m/s
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED and ap.mode == Mode.ORBIT
    assert ap.orbit is not None and ap.orbit.orbit.speed_mps == pytest.approx(math.sqrt(7.2))
    samples, statuses = _fly(ap, 45.0)
    start = samples[0][0]
    settled = [s for s in samples if s[0] > start + 5.0]  # after the speed ramp and the climb
    assert len(settled) > 2500
    assert max(abs(s[1]) for s in samples) < 0.5  # from the first step on the circle
    assert max(abs(s[1]) for s in settled) < 0.05
    assert max(abs(s[2]) for s in settled) < math.radians(2.0)  # facing the centre
    assert max(abs(s[3] + 6.0) for s in settled) < 0.05
    assert math.hypot(*ap.state.vel_ned_mps[:2]) == pytest.approx(math.sqrt(7.2), abs=0.01)
    assert 85 <= len(statuses) <= 92  # 2 Hz over 45 s
    lat, lon, _ = ap.frames.enu_to_geodetic((*CENTER_ENU, 0.0))
    last = statuses[-1]
    assert (last.radius, last.frame, last.x, last.y) == (3.0, 0, round(lat * 1e7), round(lon * 1e7))
    assert last.z == pytest.approx(SC.home.alt_amsl_m + 6.0)
    heartbeat = of_type(run_checked(ap, 1.0), "HEARTBEAT")[-1]
    assert heartbeat.custom_mode == Mode.ORBIT.custom_mode


def test_counter_clockwise_orbit_holding_the_initial_heading() -> None:
    ap, gcs = airborne(SC, altitude_m=4.0)
    heading = ap.state.yaw_rad
    assert _orbit_command(ap, gcs, -2.0, 1.5, 1.0, 4.0).result == mavlink.MAV_RESULT_ACCEPTED
    samples, _ = _fly(ap, 30.0)
    center = np.asarray(ap.frames.enu_to_ned((*CENTER_ENU, 0.0))[:2])
    offset = np.asarray(ap.state.pos_ned_m[:2]) - center
    vel = np.asarray(ap.state.vel_ned_mps[:2])
    assert offset[0] * vel[1] - offset[1] * vel[0] < 0.0  # NED: negative cross product = counter-clockwise
    assert max(abs(s[1]) for s in samples) < 0.5
    assert ap.state.yaw_rad == pytest.approx(heading, abs=1e-6)


def test_orbit_refusals() -> None:
    ap = Autopilot(SC)
    gcs = Gcs()
    assert _orbit_command(ap, gcs, 3.0, 2.0, 0.0, 5.0).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # landed
    ap, gcs = airborne(SC)
    assert _orbit_command(ap, gcs, 9.8, 2.0, 0.0, 5.0).result == mavlink.MAV_RESULT_DENIED  # leaves the bounds
    assert _orbit_command(ap, gcs, 3.0, -2.0, 0.0, 5.0).result == mavlink.MAV_RESULT_DENIED
    assert ap.mode == Mode.HOLD
    assert command_ack(ap, gcs, 176, 1, 3, 1) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # ORBIT only by DO_ORBIT


def test_unset_centre_orbits_about_the_current_position() -> None:
    """MAVSDK rounds a NaN centre to INT32_MIN in its COMMAND_INT: that is 'unset', like NaN in a COMMAND_LONG."""
    ap, gcs = airborne(SC, altitude_m=4.0)
    ap.hold_target = np.asarray(ap.frames.enu_to_ned((*CENTER_ENU, 4.0)))  # as a reposition would
    run_checked(ap, 12.0)
    start = np.asarray(ap.state.pos_ned_m)
    msg = gcs.command_int(1, 1, 3, 34, 0, 0, 2.0, 1.5, 0.0, math.nan, -(2**31), -(2**31), math.nan)
    assert of_type(ap.on_message(msg, ap.t_s), "COMMAND_ACK")[0].result == mavlink.MAV_RESULT_ACCEPTED
    assert ap.orbit is not None and ap.orbit.orbit.center_ne_m == pytest.approx(tuple(start[:2]))
    assert ap.orbit.orbit.down_m == pytest.approx(start[2])
    run_checked(ap, 20.0)
    assert ap.orbit.circling and abs(ap.orbit.radius_error_m(ap.pos())) < 0.05
