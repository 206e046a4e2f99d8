"""Commands, heartbeat, offboard streaming, telemetry and traffic, scripted with an explicit clock."""

from __future__ import annotations

import math

import pytest

from tests.vehicle_link.scripted import PEER, kinds, wire
from vehicle_link.command import Command, CommandTimings
from vehicle_link.errors import CommandError, CommandTimeout, OffboardError
from vehicle_link.heartbeat import Heartbeat
from vehicle_link.mavlink import dialect
from vehicle_link.mission_item import MissionItem
from vehicle_link.offboard import (
    OffboardStreamer,
    PositionTargetNed,
    VelocityTargetNed,
    enu_to_ned,
    plan_enu_to_vehicle_ned,
)
from vehicle_link.plan_file import Home
from vehicle_link.plan_mission import enu_to_geodetic, mission_to_enu
from vehicle_link.telemetry import Telemetry, px4_mode_name
from vehicle_link.traffic import RadiusRegistry, Traffic
from vehicle_link.transport import normalise_url

TIMINGS = CommandTimings(retry_s=1.0, attempts=3, in_progress_timeout_s=10.0)


def _command_ack(command: int, result: int, progress: int = 0) -> object:
    return wire(dialect.MAVLink_command_ack_message(command, result, progress, 0, 245, 190))


def test_command_resends_with_increasing_confirmation_then_times_out() -> None:
    command = Command(400, (1.0,), peer=PEER, timings=TIMINGS)
    first = command.start(0.0)
    assert kinds(first) == ["COMMAND_LONG"] and first[0].confirmation == 0 and first[0].param1 == 1.0
    assert command.on_tick(0.9) == []
    assert command.on_tick(1.0)[0].confirmation == 1
    assert command.on_tick(2.0)[0].confirmation == 2
    assert command.on_tick(3.0) == []
    assert command.outcome is not None and isinstance(command.outcome.error, CommandTimeout)
    assert command.outcome.error.attempts == 3


def test_command_accepted_and_unrelated_acks_ignored() -> None:
    command = Command(400, (1.0,), peer=PEER, timings=TIMINGS)
    command.start(0.0)
    command.on_message(_command_ack(176, 0), 0.1)  # another command
    command.on_message(wire(dialect.MAVLink_command_ack_message(400, 0, 0, 0, 245, 190), system_id=9), 0.1)
    assert command.outcome is None
    command.on_message(_command_ack(400, 0), 0.2)
    assert command.outcome is not None and command.outcome.ok


@pytest.mark.parametrize("result", [1, 2, 3, 4, 6])
def test_command_failure_results(result: int) -> None:
    command = Command(176, (1.0, 4.0, 3.0), peer=PEER, timings=TIMINGS)
    command.start(0.0)
    command.on_message(_command_ack(176, result), 0.1)
    assert command.outcome is not None
    error = command.outcome.error
    assert isinstance(error, CommandError) and error.result == result and error.command == 176


def test_command_in_progress_stops_resends_and_waits() -> None:
    command = Command(22, (math.nan,) * 7, peer=PEER, timings=TIMINGS)
    command.start(0.0)
    command.on_message(_command_ack(22, 5, progress=40), 0.5)
    assert command.on_tick(1.5) == [] and command.on_tick(5.0) == [] and command.progress_pct == 40
    command.on_message(_command_ack(22, 0), 6.0)
    assert command.outcome is not None and command.outcome.ok


def test_command_int_carries_dege7() -> None:
    command = Command(192, (-1, 1, 0, math.nan, 47.3977, 8.5456, 20.0), peer=PEER, as_int=True, frame=6)
    out = command.start(0.0)
    assert kinds(out) == ["COMMAND_INT"] and out[0].x == 473977000 and out[0].y == 85456000 and out[0].frame == 6


def test_heartbeat_rate_and_link_lost() -> None:
    beat = Heartbeat(target_system=1)
    out = beat.start(0.0)
    assert kinds(out) == ["HEARTBEAT"] and out[0].type == 6 and out[0].autopilot == 8
    assert beat.on_tick(0.5) == [] and kinds(beat.on_tick(1.0)) == ["HEARTBEAT"]
    assert not beat.connected(1.0)
    beat.on_message(wire(dialect.MAVLink_heartbeat_message(2, 12, 129, 67371008, 4, 3)), 1.0)
    beat.on_message(wire(dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), system_id=200), 1.5)  # a GCS
    assert beat.connected(3.9) and not beat.connected(4.0)
    assert beat.last is not None and beat.last.armed and beat.last.received_s == 1.0
    sent = sum(len(beat.on_tick(t / 10)) for t in range(11, 101))
    assert sent == 9  # 2 s .. 10 s at 1 Hz


def test_offboard_refuses_to_start_without_a_setpoint() -> None:
    with pytest.raises(OffboardError):
        OffboardStreamer(peer=PEER).start(0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        OffboardStreamer(peer=PEER, rate_hz=5.0)


def test_offboard_streams_at_rate_and_sends_changes_at_once() -> None:
    streamer = OffboardStreamer(peer=PEER, rate_hz=20.0)
    target = PositionTargetNed(north_m=1.0, east_m=2.0, down_m=-3.0, yaw_rad=0.5)
    assert streamer.set_setpoint(target, 0.0) == []
    first = streamer.start(0.0)
    assert kinds(first) == ["SET_POSITION_TARGET_LOCAL_NED"]
    assert (first[0].type_mask, first[0].coordinate_frame, first[0].x, first[0].z) == (2552, 1, 1.0, -3.0)
    ticks = [streamer.on_tick(k * 0.01) for k in range(1, 101)]
    assert sum(len(t) for t in ticks) == 20 and not streamer.stalled
    assert streamer.set_setpoint(target, 1.005) == []  # unchanged: waits for the period
    changed = streamer.set_setpoint(VelocityTargetNed(north_mps=1.0, east_mps=0.0, down_mps=0.0), 1.006)
    assert changed[0].type_mask == 2503 and changed[0].vx == 1.0
    with pytest.raises(ValueError, match="finite"):
        PositionTargetNed(north_m=math.nan, east_m=0.0, down_m=0.0)


def test_offboard_watchdog_notices_a_stall() -> None:
    streamer = OffboardStreamer(peer=PEER, rate_hz=20.0)
    streamer.set_setpoint(PositionTargetNed(north_m=0.0, east_m=0.0, down_m=-2.0), 0.0)
    streamer.start(0.0)
    streamer.on_tick(0.05)
    streamer.on_tick(0.10)
    assert not streamer.stalled
    streamer.on_tick(0.60)  # the loop was blocked for half a second
    assert streamer.stalled and streamer.stalls == 1 and streamer.longest_gap_s == pytest.approx(0.5)
    streamer.stop()
    assert streamer.on_tick(1.0) == []


def test_frames_enu_to_vehicle_ned() -> None:
    assert enu_to_ned(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert plan_enu_to_vehicle_ned((5.0, 7.0, 4.0), (2.0, 2.0, 0.0)) == (5.0, 3.0, -4.0)


def test_telemetry_snapshot_from_the_allowlist() -> None:
    telemetry = Telemetry()
    telemetry.on_message(wire(dialect.MAVLink_heartbeat_message(2, 12, 129, 67371008, 4, 3)), 1.0)
    telemetry.on_message(
        wire(dialect.MAVLink_global_position_int_message(0, 473977420, 85455940, 498000, 10000, 0, 0, 0, 0)), 1.1
    )
    telemetry.on_message(wire(dialect.MAVLink_local_position_ned_message(0, 1.0, 2.0, -10.0, 0.5, 0.0, 0.0)), 1.2)
    telemetry.on_message(wire(dialect.MAVLink_extended_sys_state_message(0, 2)), 1.3)
    telemetry.on_message(wire(dialect.MAVLink_mission_current_message(4, 301, 3)), 1.4)
    telemetry.on_message(wire(dialect.MAVLink_statustext_message(6, b"Takeoff detected")), 1.5)
    telemetry.on_message(wire(dialect.MAVLink_param_value_message(b"MIS_TAKEOFF_ALT", 2.5, 9, 1, 0)), 1.6)
    snap = telemetry.snapshot
    assert snap.mode == "MISSION" and snap.armed and snap.landed_state == 2
    assert snap.lat_deg == pytest.approx(47.397742) and snap.alt_rel_m == pytest.approx(10.0)
    assert snap.pos_ned_m == (1.0, 2.0, -10.0) and snap.vel_ned_mps[0] == 0.5
    assert (snap.mission_seq, snap.mission_total, snap.mission_state) == (4, 301, 3)
    assert snap.statustext == ("Takeoff detected",) and snap.updated_s == 1.5
    assert px4_mode_name(50593792) == "HOLD" and px4_mode_name(393216) == "OFFBOARD"


def test_traffic_tracks_move_and_expire() -> None:
    home = Home(lat_deg=47.397742, lon_deg=8.545594, alt_amsl_m=488.0)
    lat, lon, alt = enu_to_geodetic(100.0, 50.0, 30.0, home)
    traffic = Traffic(expire_s=5.0)
    position = (round(lat * 1e7), round(lon * 1e7), 0, round(alt * 1000))
    msg = dialect.MAVLink_adsb_vehicle_message(0xABCDEF, *position, 9000, 1000, -200, b"TEST1", 0, 1, 15, 0)
    traffic.on_message(wire(msg, system_id=1), 10.0)
    (track,) = traffic.tracks(10.0)
    assert track.callsign == "TEST1" and track.icao_address == 0xABCDEF
    east, north, up = track.pos_enu_m(home)
    assert east == pytest.approx(100.0, abs=0.02) and north == pytest.approx(50.0, abs=0.02)
    assert up == pytest.approx(30.0, abs=0.01)
    vel = track.vel_enu_mps()  # heading 90 deg = east, 10 m/s; flags 15 lack 128: the climb rate is not valid
    assert vel == pytest.approx((10.0, 0.0, 0.0), abs=1e-9)
    assert track.predicted_enu_m(home, 12.0)[0] == pytest.approx(130.0, abs=0.02)  # tslc 1: described at 9 s
    assert traffic.tracks(16.0) == []


def test_traffic_back_dates_by_tslc_and_reads_the_climb_only_with_flag_128() -> None:
    home = Home(lat_deg=47.397742, lon_deg=8.545594, alt_amsl_m=488.0)
    lat, lon, alt = enu_to_geodetic(0.0, 0.0, 30.0, home)
    position = (round(lat * 1e7), round(lon * 1e7), 0, round(alt * 1000))
    traffic = Traffic(expire_s=5.0)
    msg = dialect.MAVLink_adsb_vehicle_message(0x123, *position, 0, 200, -50, b"DYN1", 14, 2, 1 | 2 | 4 | 8 | 128, 0)
    traffic.on_message(wire(msg, system_id=1), 10.0)
    (track,) = traffic.tracks(10.0)
    assert track.updated_s == 8.0 and track.received_s == 10.0 and track.tslc_s == 2
    assert track.vel_enu_mps() == pytest.approx((0.0, 2.0, -0.5), abs=1e-9)
    assert track.predicted_enu_m(home, 10.0)[1] == pytest.approx(4.0, abs=0.02)  # 2 s old at 2 m/s north
    assert traffic.tracks(13.5) == []  # described 5.5 s ago: expired


def test_radius_registry_defaults_unknown_emitters() -> None:
    registry = RadiusRegistry({"dyn-1": 0.5})
    assert registry.radius_m("dyn-1") == 0.5 and registry.radius_m("stranger") == 1.0
    with pytest.raises(ValueError, match="dyn-2"):
        RadiusRegistry({"dyn-2": -1.0})


def test_mission_item_validation_and_frames() -> None:
    with pytest.raises(ValueError, match="seq"):
        MissionItem(seq=-1, frame=3, command=16)
    with pytest.raises(ValueError, match="x_dege7"):
        MissionItem(seq=0, frame=3, command=16, x_dege7=2**31)
    with pytest.raises(ValueError, match="mission_type"):
        MissionItem(seq=0, frame=3, command=16, mission_type=7)
    home = Home(lat_deg=47.0, lon_deg=8.0, alt_amsl_m=400.0)
    with pytest.raises(ValueError, match="frame must be 3"):
        mission_to_enu([MissionItem(seq=0, frame=0, command=16)], home)
    speed = MissionItem(seq=0, frame=3, command=178, param2=2.0)
    assert mission_to_enu([speed], home) == []  # DO commands have no position


@pytest.mark.parametrize(
    ("url", "device"),
    [
        ("udpin:0.0.0.0:14550", "udpin:0.0.0.0:14550"),
        ("udpin://127.0.0.1:14550", "udpin:127.0.0.1:14550"),
        ("udp://:14540", "udpin:0.0.0.0:14540"),
        ("tcp://10.0.0.2:5760", "tcp:10.0.0.2:5760"),
        ("serial:///dev/ttyUSB0", "/dev/ttyUSB0"),
    ],
)
def test_connection_strings(url: str, device: str) -> None:
    assert normalise_url(url) == device


@pytest.mark.parametrize("url", ["radio", "udpin:14550", "udpin:host:port", "tcp:h:70000"])
def test_bad_connection_strings(url: str) -> None:
    with pytest.raises(ValueError, match="connection string"):
        normalise_url(url)
