"""Fence and rally plans at the message level (pymavlink messages, the autopilot sans-I/O): the protocol's edges,
the fence's semantics in flight (every GF_ACTION), and RTL to the nearest rally point."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sim.autopilot import Autopilot
from sim.frames import Frames
from sim.messages import Outgoing
from sim.modes import Mode
from sim.scenario import SimScenario

from .helpers import Gcs, airborne, command_ack, of_type, run_checked, run_for, scenario, stream_setpoints

FENCE, RALLY, ALL = 1, 2, 255
SC: SimScenario = replace(scenario("paper-map1"), boxes=(), cylinders=(), spheres=())  # spawn (2, 2)
FRAMES = Frames(home=SC.home, spawn_enu_m=SC.spawn_enu_m)
SQUARE_ENU = [(0.5, 0.5), (8.0, 0.5), (8.0, 8.0), (0.5, 8.0)]


def _latlon(x: float, y: float) -> tuple[int, int]:
    lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
    return round(lat * 1e7), round(lon * 1e7)


def _item(gcs: Gcs, seq: int, command: int, x: float, y: float, param1: float, mission_type: int) -> Any:
    lat, lon = _latlon(x, y)
    return gcs.mission_item_int(1, 1, seq, 5, command, 0, 1, param1, 0.0, 0.0, 0.0, lat, lon, 0.0, mission_type)


def _polygon(gcs: Gcs, points: list[tuple[float, float]], command: int = 5001, first: int = 0) -> list[Any]:
    return [_item(gcs, first + k, command, x, y, len(points), FENCE) for k, (x, y) in enumerate(points)]


def _upload(ap: Autopilot, gcs: Gcs, items: list[Any], mission_type: int) -> list[Outgoing]:
    """COUNT and then every item, as fast as the vehicle asks; returns everything it answered."""
    out = ap.on_message(gcs.mission_count(1, 1, len(items), mission_type), ap.t_s)
    requests = of_type(out, "MISSION_REQUEST_INT")
    for item in items:
        assert requests and requests[-1].seq == item.seq and requests[-1].mission_type == mission_type
        replies = ap.on_message(item, ap.t_s)
        out += replies
        requests = of_type(replies, "MISSION_REQUEST_INT")
    return out


def _acks(out: list[Outgoing]) -> list[tuple[int, int]]:
    return [(m.type, m.mission_type) for m in of_type(out, "MISSION_ACK")]


def _texts(out: list[Outgoing]) -> list[str]:
    return [m.text for m in of_type(out, "STATUSTEXT")]


def _count(ap: Autopilot, gcs: Gcs, mission_type: int) -> int:
    reply = of_type(ap.on_message(gcs.mission_request_list(1, 1, mission_type), ap.t_s), "MISSION_COUNT")
    assert reply[0].mission_type == mission_type
    return int(reply[0].count)


def test_autopilot_version_advertises_fence_and_rally() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    version = of_type(ap.on_message(gcs.command(512, 148), 0.0), "AUTOPILOT_VERSION")[0]
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY


def test_mixed_fence_round_trips_and_each_plan_clears_on_its_own() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    fence = [
        *_polygon(gcs, SQUARE_ENU),
        _item(gcs, 4, 5004, 5.0, 5.0, 1.5, FENCE),
        *_polygon(gcs, SQUARE_ENU[:3], 5001, 5),
    ]
    assert _acks(_upload(ap, gcs, fence, FENCE)) == [(mavlink.MAV_MISSION_ACCEPTED, FENCE)]
    rally = [_item(gcs, 0, 5100, 10.0, 10.0, 0.0, RALLY)]
    assert _acks(_upload(ap, gcs, rally, RALLY)) == [(mavlink.MAV_MISSION_ACCEPTED, RALLY)]
    mission = [gcs.mission_item_int(1, 1, 0, 3, 16, 0, 1, 0, 0.5, 0, 0, *_latlon(2.0, 2.0), 3.0, 0)]
    assert _acks(_upload(ap, gcs, mission, 0)) == [(mavlink.MAV_MISSION_ACCEPTED, 0)]
    assert (_count(ap, gcs, 0), _count(ap, gcs, FENCE), _count(ap, gcs, RALLY)) == (1, 8, 1)
    circle = of_type(ap.on_message(gcs.mission_request_int(1, 1, 4, FENCE), ap.t_s), "MISSION_ITEM_INT")[0]
    assert (circle.command, circle.param1, circle.mission_type) == (5004, 1.5, FENCE)
    assert (circle.x, circle.y) == _latlon(5.0, 5.0)
    legacy = of_type(ap.on_message(gcs.mission_request(1, 1, 0, RALLY), ap.t_s), "MISSION_ITEM")[0]
    assert (legacy.command, legacy.mission_type) == (5100, RALLY)
    assert [type(z).__name__ for z in ap.fence.zones] == ["FencePolygon", "FenceCircle", "FencePolygon"]
    assert len(ap.rally_enu_m) == 1

    assert _acks(ap.on_message(gcs.mission_clear_all(1, 1, FENCE), ap.t_s)) == [(0, FENCE)]
    assert (_count(ap, gcs, 0), _count(ap, gcs, FENCE), _count(ap, gcs, RALLY)) == (1, 0, 1)
    assert ap.fence.empty and len(ap.rally_enu_m) == 1
    assert _acks(ap.on_message(gcs.mission_clear_all(1, 1, ALL), ap.t_s)) == [(0, ALL)]
    assert (_count(ap, gcs, 0), _count(ap, gcs, FENCE), _count(ap, gcs, RALLY)) == (0, 0, 0)
    assert ap.rally_enu_m == () and ap.mission.total == 0


def test_polygon_with_fewer_than_three_vertices_is_invalid_and_the_old_fence_stays() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    _upload(ap, gcs, _polygon(gcs, SQUARE_ENU), FENCE)
    out = ap.on_message(gcs.mission_count(1, 1, 2, FENCE), ap.t_s)
    out += ap.on_message(_polygon(gcs, SQUARE_ENU[:2])[0], ap.t_s)
    assert _acks(out) == [(mavlink.MAV_MISSION_INVALID, FENCE)]
    assert any("Fence refused: item 0: polygon of 2 vertices" in t for t in _texts(out))
    assert _count(ap, gcs, FENCE) == 4 and len(ap.fence.zones) == 1
    short = _polygon(gcs, SQUARE_ENU)[:3]  # announces 4 vertices, brings 3
    assert _acks(_upload(ap, gcs, short, FENCE))[-1] == (mavlink.MAV_MISSION_INVALID, FENCE)
    mission_item = gcs.mission_item_int(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, *_latlon(2.0, 2.0), 3.0, FENCE)
    assert _acks(_upload(ap, gcs, [mission_item], FENCE)) == [(mavlink.MAV_MISSION_UNSUPPORTED, FENCE)]
    outside = _item(gcs, 0, 5100, 30.0, 2.0, 0.0, RALLY)
    assert _acks(_upload(ap, gcs, [outside], RALLY)) == [(mavlink.MAV_MISSION_INVALID, RALLY)]


def test_a_zone_excluding_home_or_the_flying_vehicle_is_dropped_not_enforced() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    far = [(10.0, 10.0), (15.0, 10.0), (15.0, 15.0)]  # an inclusion polygon that leaves home out
    out = _upload(ap, gcs, _polygon(gcs, far), FENCE) + run_for(ap, 0.02)
    assert _acks(out) == [(0, FENCE)] and "Geofence invalid, doesn't contain Home position" in _texts(out)
    assert ap.fence.empty and _count(ap, gcs, FENCE) == 3  # stored (and downloadable), not active

    ap, gcs = airborne(SC)
    ap.hold_target = ap.frames.enu_to_ned((6.0, 2.0, 3.0))  # as a reposition would
    run_checked(ap, 8.0)
    hole = [_item(gcs, 0, 5004, 6.0, 2.0, 1.0, FENCE), _item(gcs, 1, 5004, 14.0, 14.0, 1.0, FENCE)]
    out = _upload(ap, gcs, hole, FENCE) + run_for(ap, 1.0)
    assert _acks(out) == [(0, FENCE)]
    assert "Geofence invalid, doesn't contain vehicle position" in _texts(out)
    assert [z.label for z in ap.fence.zones] == ["exclusion circle at item 1"]
    assert ap.mode == Mode.HOLD and not [e for e in ap.events if e["event"] == "geofence_breach"]


def _breach(action: int) -> tuple[Autopilot, list[Outgoing]]:
    """Airborne inside the square fence, GF_ACTION = ``action``, then 3 m/s east in offboard for 4 s."""
    ap, gcs = airborne(SC)
    assert _acks(_upload(ap, gcs, _polygon(gcs, SQUARE_ENU), FENCE)) == [(0, FENCE)]
    ap.params.set("GF_ACTION", action)
    out = stream_setpoints(ap, gcs, 0.2, 2503, vel=(0.0, 3.0, 0.0))
    assert command_ack(ap, gcs, 176, 1, 6, 0) == 0
    return ap, out + stream_setpoints(ap, gcs, 4.0, 2503, vel=(0.0, 3.0, 0.0))


@pytest.mark.parametrize(
    ("action", "mode", "text"),
    [
        (0, Mode.OFFBOARD, None),
        (1, Mode.OFFBOARD, "Geofence breached: warning only"),
        (2, Mode.HOLD, "Geofence breached: holding"),
        (3, Mode.RTL, "Geofence breached: returning"),
        (5, Mode.LAND, "Geofence breached: landing"),
    ],
)
def test_breach_takes_the_gf_action(action: int, mode: Mode, text: str | None) -> None:
    ap, out = _breach(action)
    assert ap.mode == mode
    texts = [t for t in _texts(out) if t.startswith("Geofence breached")]
    assert texts == ([] if text is None else [text])
    breaches = [e for e in ap.events if e["event"] == "geofence_breach"]
    assert len(breaches) == 1 and breaches[0]["action"] == action
    assert breaches[0]["zones"] == ["inclusion polygon at item 0"]
    assert breaches[0]["pos_enu_m"][0] == pytest.approx(8.0, abs=0.05)  # caught within one step of the line
    assert any(not m.onboard_control_sensors_health & (1 << 20) for m in of_type(out, "SYS_STATUS"))
    assert ap.fence_ok  # the scenario bounds (20 m) were not reached: a fence of their own


def test_flight_termination_falls_disarms_and_stays_down() -> None:
    ap, out = _breach(4)
    assert ap.terminated and "Flight termination: motors off" in _texts(out)
    out = run_for(ap, 10.0)  # not run_checked: the impact breaks the acceleration limit, by design
    assert ap.state.landed and not ap.state.armed
    assert {m.system_status for m in of_type(out, "HEARTBEAT")} == {mavlink.MAV_STATE_FLIGHT_TERMINATION}
    gcs = Gcs()
    assert command_ack(ap, gcs, 400, 1) == 2  # DENIED: PX4 needs a reboot


def test_arming_outside_the_fence_is_denied() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    ap.state = replace(ap.state, pos_ned_m=ap.frames.enu_to_ned((9.0, 2.0, 0.0)))  # landed outside the square
    _upload(ap, gcs, _polygon(gcs, SQUARE_ENU), FENCE)
    out = run_for(ap, 0.1)
    assert any(not m.onboard_control_sensors_health & (1 << 20) for m in of_type(out, "SYS_STATUS"))
    assert command_ack(ap, gcs, 400, 1) == 2
    ap.params.set("GF_ACTION", 0)
    assert command_ack(ap, gcs, 400, 1) == 0


@pytest.mark.parametrize(("start_enu", "lands_enu"), [((9.0, 12.0), (10.0, 10.0)), ((4.0, 4.0), (2.0, 2.0))])
def test_rtl_lands_at_the_nearest_of_home_and_the_rally_points(
    start_enu: tuple[float, float], lands_enu: tuple[float, float]
) -> None:
    ap, gcs = airborne(SC)
    rally = [_item(gcs, 0, 5100, 10.0, 10.0, 0.0, RALLY), _item(gcs, 1, 5100, 18.0, 2.0, 0.0, RALLY)]
    assert _acks(_upload(ap, gcs, rally, RALLY)) == [(0, RALLY)]
    ap.hold_target = ap.frames.enu_to_ned((*start_enu, 3.0))
    run_checked(ap, 12.0)
    assert command_ack(ap, gcs, 20) == 0
    run_checked(ap, 40.0, stop=lambda a: not a.state.armed)
    enu = ap.pos_enu()
    assert not ap.state.armed and math.hypot(enu[0] - lands_enu[0], enu[1] - lands_enu[1]) < 0.2


def test_a_mission_upload_outside_the_fence_leaves_the_fence_alone() -> None:
    ap, _ = _breach(1)  # warning only: the vehicle flies on, outside
    gcs = Gcs()
    mission = [gcs.mission_item_int(1, 1, 0, 3, 16, 0, 1, 0, 0.5, 0, 0, *_latlon(4.0, 4.0), 3.0, 0)]
    assert _acks(_upload(ap, gcs, mission, 0)) == [(0, 0)]
    run_for(ap, 0.1)
    assert len(ap.fence.zones) == 1 and not ap.plan_fence_ok
    assert not [e for e in ap.events if e["event"] == "geofence_zone_dropped"]


def test_a_reposition_the_fence_does_not_allow_is_denied() -> None:
    ap, gcs = airborne(SC)
    _upload(ap, gcs, [*_polygon(gcs, SQUARE_ENU), _item(gcs, 4, 5004, 6.0, 6.0, 1.0, FENCE)], FENCE)
    alt = SC.home.alt_amsl_m + 3.0
    for x, y, result in ((12.0, 4.0, 2), (6.0, 6.0, 2), (4.0, 6.0, 0)):  # outside, in the hole, allowed
        lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
        assert command_ack(ap, gcs, 192, -1, 0, 0, math.nan, lat, lon, alt) == result
