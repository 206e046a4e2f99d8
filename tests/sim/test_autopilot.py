"""The autopilot as a sans-I/O machine: identity, streams, commands, parameters, timers, safety."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sim.autopilot import Autopilot
from sim.modes import LandedState, Mode, mode_from_custom
from sim.params import INT32, decode_param_value, encode_param_value

from .helpers import Gcs, airborne, of_type, run_checked, run_for, scenario
from .helpers import command_ack as _ack
from .helpers import send_setpoint as _setpoint
from .helpers import stream_setpoints as _stream

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED = 0, 1, 2, 3


def _airborne(altitude_m: float = 3.0, name: str = "paper-map1") -> tuple[Autopilot, Gcs]:
    return airborne(scenario(name), altitude_m)


def test_px4_mode_encoding() -> None:
    assert Mode.HOLD.custom_mode == 50593792
    assert Mode.MISSION.custom_mode == 67371008
    assert Mode.OFFBOARD.custom_mode == 393216
    assert mode_from_custom(4, 3) == Mode.HOLD and mode_from_custom(6, 0) == Mode.OFFBOARD
    assert mode_from_custom(9, 0) is None


def test_default_streams_rates_in_simulation_time() -> None:
    ap = Autopilot(scenario())
    out = run_for(ap, 10.0)
    counts = {kind: len(of_type(out, kind)) for kind in ("HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED", "VFR_HUD")}
    # every stream starts at the first tick (t = 0.01 s), then one per interval up to and including t = 10 s
    assert counts == {"HEARTBEAT": 11, "ATTITUDE": 101, "LOCAL_POSITION_NED": 51, "VFR_HUD": 41}
    assert 5 <= len(of_type(out, "HOME_POSITION")) <= 6 and 5 <= len(of_type(out, "BATTERY_STATUS")) <= 6
    heartbeat = of_type(out, "HEARTBEAT")[0]
    assert (heartbeat.type, heartbeat.autopilot, heartbeat.custom_mode) == (2, 12, Mode.HOLD.custom_mode)
    assert heartbeat.base_mode & 1 and not heartbeat.base_mode & 128 and heartbeat.system_status == 3
    status = of_type(out, "SYS_STATUS")[0]
    for bit in (32, 1 << 20, 1 << 28):  # GPS, GEOFENCE, PREARM_CHECK: present, enabled, healthy
        assert status.onboard_control_sensors_present & bit
        assert status.onboard_control_sensors_enabled & bit and status.onboard_control_sensors_health & bit
    assert of_type(out, "ATTITUDE")[-1].time_boot_ms == 10_000
    assert of_type(out, "EXTENDED_SYS_STATE")[0].landed_state == LandedState.ON_GROUND
    assert not of_type(out, "POSITION_TARGET_LOCAL_NED")  # only in offboard


def test_set_message_interval_and_request_message() -> None:
    ap, gcs = Autopilot(scenario()), Gcs()
    assert _ack(ap, gcs, 511, 30, 50_000) == ACCEPTED  # ATTITUDE at 20 Hz
    assert _ack(ap, gcs, 511, 32, -1) == ACCEPTED  # LOCAL_POSITION_NED off
    out = run_for(ap, 2.0)
    assert len(of_type(out, "ATTITUDE")) == 41 and not of_type(out, "LOCAL_POSITION_NED")  # at once, then 20 Hz
    assert _ack(ap, gcs, 511, 32, 0) == ACCEPTED  # default again
    assert len(of_type(run_for(ap, 2.0), "LOCAL_POSITION_NED")) == 11
    assert _ack(ap, gcs, 511, 9999, 1000) == DENIED
    replies = ap.on_message(gcs.command(512, 148), ap.t_s)
    assert [r.msg.get_type() for r in replies] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert replies[1].msg.capabilities & (4 | 8 | 128 | 8192) == 4 | 8 | 128 | 8192 and replies[1].msg.uid
    replies = ap.on_message(gcs.command(512, 242), ap.t_s)
    assert [r.msg.get_type() for r in replies] == ["COMMAND_ACK", "HOME_POSITION"]
    assert _ack(ap, gcs, 512, 397) == UNSUPPORTED
    assert _ack(ap, gcs, 31337) == UNSUPPORTED


def test_arm_takeoff_nan_params_use_mis_takeoff_alt_and_land_disarms() -> None:
    ap, gcs = _airborne(altitude_m=4.0)
    assert ap.pos_enu()[2] == pytest.approx(4.0, abs=0.15)
    assert _ack(ap, gcs, 400, 0) == DENIED  # not in the air
    assert _ack(ap, gcs, 400, 1) == ACCEPTED  # idempotent
    assert _ack(ap, gcs, 21) == ACCEPTED
    assert _ack(ap, gcs, 21) == ACCEPTED
    run_checked(ap, 10.0, stop=lambda a: a.state.landed)
    assert ap.state.landed and ap.state.armed
    run_for(ap, 1.9)
    assert ap.state.armed
    run_for(ap, 0.2)
    assert not ap.state.armed  # COM_DISARM_LAND = 2 s


def test_disarm_ten_seconds_after_arming_without_takeoff() -> None:
    ap, gcs = Autopilot(scenario()), Gcs()
    assert _ack(ap, gcs, 400, 1) == ACCEPTED
    run_for(ap, 9.9)
    assert ap.state.armed
    run_for(ap, 0.2)
    assert not ap.state.armed


def test_mode_changes_by_command_and_by_set_mode() -> None:
    ap, gcs = _airborne()
    assert _ack(ap, gcs, 176, 1, 4, 4) == TEMPORARILY_REJECTED  # no mission
    assert _ack(ap, gcs, 176, 1, 6, 0) == TEMPORARILY_REJECTED  # no setpoints
    assert _ack(ap, gcs, 176, 1, 1, 0) == TEMPORARILY_REJECTED  # manual: no RC
    assert _ack(ap, gcs, 176, 1, 4, 6) == ACCEPTED and ap.mode == Mode.LAND
    ap.on_message(gcs.set_mode(1, 1, Mode.HOLD.custom_mode), ap.t_s)
    assert ap.mode == Mode.HOLD
    ap.on_message(gcs.set_mode(1, 1, Mode.RTL.custom_mode), ap.t_s)
    assert ap.mode == Mode.RTL
    out = run_checked(ap, 30.0, stop=lambda a: not a.state.armed)
    assert not ap.state.armed and math.hypot(*ap.state.pos_ned_m[:2]) < 0.3
    assert LandedState.LANDING in [m.landed_state for m in of_type(out, "EXTENDED_SYS_STATE")]


def test_parameters_list_read_set_and_bytewise_ints() -> None:
    ap, gcs = Autopilot(scenario()), Gcs()
    values = of_type(ap.on_message(gcs.param_request_list(1, 1), 0.0), "PARAM_VALUE")
    assert len(values) == len(ap.params) and [v.param_index for v in values] == list(range(len(ap.params)))
    assert {v.param_count for v in values} == {len(ap.params)}
    names = {v.param_id for v in values}
    assert {"MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "SIM_MAX_SPEED"} <= names
    loss = of_type(ap.on_message(gcs.param_request_read(1, 1, b"COM_OF_LOSS_T", -1), 0.0), "PARAM_VALUE")[0]
    assert loss.param_value == pytest.approx(1.0)
    by_index = of_type(ap.on_message(gcs.param_request_read(1, 1, b"", loss.param_index), 0.0), "PARAM_VALUE")[0]
    assert by_index.param_id == "COM_OF_LOSS_T"
    echo = of_type(
        ap.on_message(gcs.param_set(1, 1, b"COM_OBL_RC_ACT", encode_param_value(4, INT32), INT32), 0.0), "PARAM_VALUE"
    )
    assert decode_param_value(echo[0].param_value, INT32) == 4 and ap.params.get("COM_OBL_RC_ACT") == 4
    echo = of_type(ap.on_message(gcs.param_set(1, 1, b"SIM_MAX_SPEED", 99.0, 9), 0.0), "PARAM_VALUE")
    assert echo[0].param_value == pytest.approx(ap.scenario.limits.max_speed_mps)  # read-only: unchanged echo
    assert of_type(ap.on_message(gcs.param_request_read(1, 1, b"NO_SUCH", -1), 0.0), "PARAM_VALUE") == []


def test_offboard_target_straight_above_is_reached_within_the_pitch_limit() -> None:
    ap, gcs = _airborne()
    start = ap.state.pos_ned_m
    target = (start[0], start[1], start[2] - 4.0)
    _setpoint(ap, gcs, 2552, pos=target)
    assert _ack(ap, gcs, 176, 1, 6, 0) == ACCEPTED
    out = _stream(ap, gcs, 40.0, 2552, pos=target)
    assert math.dist(ap.state.pos_ned_m, target) < 0.1
    echo = of_type(out, "POSITION_TARGET_LOCAL_NED")[-1]
    assert (echo.x, echo.y, echo.z, echo.type_mask) == pytest.approx((*target, 2552))


def test_velocity_setpoints_breach_the_fence_then_hold() -> None:
    ap, gcs = _airborne()
    _setpoint(ap, gcs, 2503, vel=(-3.0, 0.0, 0.0))  # south, out of the bounds' y = 0 side
    assert _ack(ap, gcs, 176, 1, 6, 0) == ACCEPTED
    out = _stream(ap, gcs, 3.0, 2503, vel=(-3.0, 0.0, 0.0))
    assert ap.mode == Mode.HOLD
    texts = [m.text for m in of_type(out, "STATUSTEXT")]
    assert any("Geofence" in t for t in texts)
    assert any(not m.onboard_control_sensors_health & (1 << 20) for m in of_type(out, "SYS_STATUS"))
    run_checked(ap, 5.0)
    assert ap.fence_ok and ap.world.inside_bounds(ap.pos_enu())


def test_collision_is_reported_critical_once() -> None:
    ap, gcs = _airborne()  # map1: box [4,5,0]-[7,8,12], start (2,2)
    _setpoint(ap, gcs, 2503, vel=(2.0, 2.0, 0.0))  # north-east, into the box
    assert _ack(ap, gcs, 176, 1, 6, 0) == ACCEPTED
    out = _stream(ap, gcs, 3.0, 2503, vel=(2.0, 2.0, 0.0))
    critical = [m for m in of_type(out, "STATUSTEXT") if m.severity == 2 and "COLLISION" in m.text]
    assert len(critical) == 1 and "obstacles[0]" in critical[0].text
    assert [e["obstacle"] for e in ap.events if e["event"] == "collision"] == ["obstacles[0]"]


def test_adsb_reports_moving_obstacles() -> None:
    ap = Autopilot(scenario("paper-dynamic"))
    out = run_for(ap, 3.0)
    reports = of_type(out, "ADSB_VEHICLE")
    assert {r.callsign for r in reports} == {"dyn-1", "dyn-2"} and len(reports) == 14  # 2 Hz each, t = 0.01 .. 3.0 s
    last = [r for r in reports if r.callsign == "dyn-1"][-1]
    track = ap.world.tracks[0]
    lat, lon, _ = ap.frames.enu_to_geodetic(tuple(track.position_enu_m(ap.t_s)))
    assert (last.lat, last.lon) == (round(lat * 1e7), round(lon * 1e7))
    assert last.emitter_type == 14 and last.flags & 0b11111 == 0b11111
    assert last.altitude == round((ap.scenario.home.alt_amsl_m + 4.0) * 1000)


def test_log_records_have_the_documented_fields() -> None:
    ap = Autopilot(scenario("paper-dynamic"))
    run_for(ap, 1.0)
    assert len(ap.records) == 10
    record = ap.records[-1]
    assert set(record) >= {"t", "pos_enu_m", "vel_enu_mps", "yaw_deg", "mode", "armed", "nearest_static_m", "dynamic_m"}
    assert record["pos_enu_m"] == [2.0, 2.0, 0.0] and set(record["dynamic_m"]) == {"dyn-1", "dyn-2"}
    assert record["nearest_static_m"] == pytest.approx(
        float(ap.world.nearest_static_m(np.array([2.0, 2.0, 0.0]))), abs=1e-4
    )


def test_reposition_and_change_speed() -> None:
    ap, gcs = _airborne()
    lat, lon, _ = ap.frames.enu_to_geodetic((3.0, 3.0, 0.0))
    assert _ack(ap, gcs, 178, 1, 1.0) == ACCEPTED
    assert _ack(ap, gcs, 192, -1, 0, 0, math.nan, lat, lon, ap.scenario.home.alt_amsl_m + 3.5) == ACCEPTED
    run_checked(ap, 15.0)
    assert ap.pos_enu() == pytest.approx((3.0, 3.0, 3.5), abs=0.1)
    assert _ack(ap, gcs, 192, -1, 0, 0, math.nan, lat, lon, ap.scenario.home.alt_amsl_m + 300) == DENIED


def test_set_current_and_mavproxy_style_relative_takeoff() -> None:
    ap, gcs = Autopilot(scenario()), Gcs()
    lat, lon, _ = ap.frames.enu_to_geodetic((3.0, 2.0, 0.0))
    ap.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    for seq in range(2):
        ap.on_message(
            gcs.mission_item_int(
                1, 1, seq, 3, 16, 0, 1, 0, 0.5, 0, 0, round(lat * 1e7), round(lon * 1e7) + seq * 100, 3.0, 0
            ),
            0.0,
        )
    replies = ap.on_message(gcs.command(224, 1), ap.t_s)
    assert of_type(replies, "COMMAND_ACK")[0].result == ACCEPTED
    current = of_type(run_for(ap, 0.01), "MISSION_CURRENT")
    assert current and current[0].seq == 1 and current[0].total == 2
    assert of_type(ap.on_message(gcs.mission_set_current(1, 1, 0), ap.t_s), "MISSION_CURRENT")[0].seq == 0
    assert _ack(ap, gcs, 224, 7) == DENIED
    assert _ack(ap, gcs, 400, 1) == ACCEPTED
    assert _ack(ap, gcs, 22, 0, 0, 0, 0, 0, 0, 4.0) == ACCEPTED  # "takeoff 4" from MAVProxy
    run_checked(ap, 15.0, stop=lambda a: a.mode == Mode.HOLD)
    assert ap.pos_enu()[2] == pytest.approx(4.0, abs=0.15)


_value = st.one_of(
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e30, -1e30, 0.0]),
)
_setpoints = st.lists(
    st.tuples(
        st.sampled_from([2552, 2503, 2496, 3576, 0, 4095, 7]),  # MAVSDK's masks, all-used, none-used, odd
        st.tuples(_value, _value, _value),
        st.tuples(_value, _value, _value),
        st.integers(min_value=1, max_value=60),  # how many 10 ms steps until the next setpoint
    ),
    min_size=1,
    max_size=15,
)


_ZERO = (0.0, 0.0, 0.0)


@settings(max_examples=25, deadline=None)
@given(sequence=_setpoints)
# found by an explore run: a velocity setpoint diving into the ground (the floor stopped it at 0.34 m/s in 10 ms)
@example(sequence=[*[(2552, _ZERO, _ZERO, 1)] * 5, (2552, _ZERO, _ZERO, 32), (2503, _ZERO, (0.0, 1e30, 1e30), 1)])
def test_hostile_offboard_setpoints_never_break_a_limit(sequence: list) -> None:
    ap, gcs = _airborne()
    mode_requested = False
    for mask, pos, vel, steps in sequence:
        msg = gcs.set_position_target_local_ned(0, 1, 1, 1, mask, *pos, *vel, 0, 0, 0, math.nan, 0)
        ap.on_message(msg, ap.t_s)
        if not mode_requested:
            _ack(ap, gcs, 176, 1, 6, 0)
            mode_requested = True
        run_checked(ap, steps * ap.dt_s)
    run_checked(ap, 2.0)  # including the loss failsafe that follows
    assert ap.mode != Mode.OFFBOARD
    assert ap.world.inside_bounds(ap.pos_enu(), tolerance_m=5.0)


def test_climbing_circle_near_the_fence_stays_inside_the_bounds() -> None:
    ap, gcs = _airborne()
    sc = ap.scenario
    corner = ap.frames.enu_to_ned((sc.bounds_max_enu_m[0] - 1.0, sc.bounds_max_enu_m[1] - 1.0, 3.0))
    above = (corner[0], corner[1], corner[2] - 4.0)
    _setpoint(ap, gcs, 2552, pos=corner)
    assert _ack(ap, gcs, 176, 1, 6, 0) == ACCEPTED
    for target in (corner, above):
        for _ in range(800):
            _setpoint(ap, gcs, 2552, pos=target)
            run_checked(ap, 0.05)
            assert ap.world.inside_bounds(ap.pos_enu()), ap.pos_enu()
            if math.dist(ap.state.pos_ned_m, target) < 0.1:
                break
        assert math.dist(ap.state.pos_ned_m, target) < 0.1 and ap.mode == Mode.OFFBOARD
    assert not [e for e in ap.events if e["event"] == "geofence_breach"]


def test_collision_with_a_moving_obstacle_is_reported() -> None:
    ap, gcs = _airborne(altitude_m=4.0, name="paper-dynamic")
    track = next(t for t in ap.world.tracks if t.spec.id == "dyn-1")
    cx, cy, cz = track.spec.motion.center_enu_m
    circle_radius_m = track.spec.motion.radius_m
    on_its_circle = ap.frames.enu_to_ned((cx - circle_radius_m, cy, cz))  # phase pi, clear of boxes
    lat, lon, _ = ap.frames.enu_to_geodetic((cx - circle_radius_m, cy, 0.0))
    assert _ack(ap, gcs, 192, -1, 0, 0, math.nan, lat, lon, ap.scenario.home.alt_amsl_m + cz) == ACCEPTED
    out = run_checked(ap, 120.0, stop=lambda a: any(e["event"] == "collision" for e in a.events))
    hits = [e for e in ap.events if e["event"] == "collision"]
    assert hits and hits[0]["obstacle"] == "dyn-1"
    assert track.arc_m(hits[0]["t"]) / circle_radius_m > 2.0  # it came round to the vehicle
    assert math.dist(ap.state.pos_ned_m, on_its_circle) < 1.0
    assert any(m.severity == 2 and "dyn-1" in m.text for m in of_type(out, "STATUSTEXT"))


def test_integer_velocities_stay_inside_the_pitch_cone_in_level_flight() -> None:
    from dataclasses import replace

    from sim.telemetry import build

    ap = Autopilot(scenario())
    snap = replace(ap.snapshot(), vel_ned_mps=(0.0042, 0.0042, -0.0059), landed_state=LandedState.IN_AIR)
    level = build("GLOBAL_POSITION_INT", snap)[0]
    assert (level.vx, level.vy, level.vz) == (0, 0, 0)  # plain rounding would say (0, 0, -1): 90 deg
    fast = build("GLOBAL_POSITION_INT", replace(snap, vel_ned_mps=(3.0, 0.0, -2.9)))[0]
    assert (fast.vx, fast.vz) == (300, -290)
    climbing = build(
        "GLOBAL_POSITION_INT", replace(snap, vel_ned_mps=(0.0, 0.0, -1.5), landed_state=LandedState.TAKEOFF)
    )[0]
    assert climbing.vz == -150


def test_body_frame_velocity_setpoints_are_turned_by_the_heading() -> None:
    ap, gcs = _airborne()
    ap.state = dataclasses.replace(ap.state, yaw_rad=math.pi / 2)  # facing east
    ap.on_message(gcs.set_position_target_local_ned(0, 1, 1, 8, 1991, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0), ap.t_s)
    assert ap.setpoint is not None and ap.setpoint.vel_ned_mps == pytest.approx((0.0, 1.0, 0.0))
    ap.on_message(gcs.set_position_target_local_ned(0, 1, 1, 12, 1991, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0), ap.t_s)
    assert ap.setpoint.vel_ned_mps == pytest.approx((0.0, 1.0, 0.0))  # other frames are ignored
