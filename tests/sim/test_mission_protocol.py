"""The vehicle side of the mission protocol, scripted message by message (no sockets, no sleeps)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from sim import mission_items as mi
from sim.autopilot import Autopilot
from sim.frames import Frames
from sim.messages import Outgoing
from sim.mission_protocol import MissionProtocol

from .helpers import Gcs, of_type, scenario

SC = scenario("paper-map1")
FRAMES = Frames(home=SC.home, spawn_enu_m=SC.spawn_enu_m)


def _protocol(max_items: int = 1000) -> MissionProtocol:
    def check_mission(items: list[mi.MissionItem]) -> str | None:
        return mi.check_mission(items, FRAMES, SC.limits.max_pitch_deg, SC.limits.max_turn_deg)

    return MissionProtocol(
        check_item=lambda item: mi.check_item(item, SC, FRAMES), check_mission=check_mission, max_items=max_items
    )


def _latlon(x: float, y: float) -> tuple[int, int]:
    lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
    return round(lat * 1e7), round(lon * 1e7)


def _item(gcs: Gcs, seq: int, x: float, y: float, z: float, *, command: int = 16, frame: int = 3) -> Any:
    lat, lon = _latlon(x, y)
    return gcs.mission_item_int(1, 1, seq, frame, command, 0, 1, 0.0, 0.5, 0.0, 0.0, lat, lon, z, 0)


ROUTE = [(2.0, 2.0, 3.0), (3.0, 2.0, 3.2), (4.0, 2.2, 3.4), (5.0, 2.6, 3.5)]


def _requests(out: list[Outgoing]) -> list[int]:
    return [m.seq for m in of_type(out, "MISSION_REQUEST_INT")]


def _acks(out: list[Outgoing]) -> list[int]:
    return [m.type for m in of_type(out, "MISSION_ACK")]


def _upload(
    protocol: MissionProtocol, gcs: Gcs, route: list[tuple[float, float, float]], t: float = 0.0
) -> list[Outgoing]:
    out = protocol.on_message(gcs.mission_count(1, 1, len(route), 0), t)
    for seq, point in enumerate(route):
        out = protocol.on_message(_item(gcs, seq, *point), t)
    return out


def test_upload_requests_each_item_and_acks() -> None:
    protocol, gcs = _protocol(), Gcs()
    out = protocol.on_message(gcs.mission_count(1, 1, 3, 0), 0.0)
    assert _requests(out) == [0]
    assert out[0].link_id == 0 and out[0].msg.target_system == 245 and out[0].msg.target_component == 190
    assert _requests(protocol.on_message(_item(gcs, 0, *ROUTE[0]), 0.1)) == [1]
    assert _requests(protocol.on_message(_item(gcs, 1, *ROUTE[1]), 0.2)) == [2]
    out = protocol.on_message(_item(gcs, 2, *ROUTE[2]), 0.3)
    assert _acks(out) == [mi.MISSION_ACCEPTED]
    assert len(protocol.items) == 3 and protocol.version == 1


def test_lost_request_is_resent_after_250_ms_and_abort_after_5_s() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    assert protocol.on_tick(0.2) == []
    assert _requests(protocol.on_tick(0.25)) == [0]
    assert protocol.on_tick(0.3) == []
    assert _requests(protocol.on_tick(0.5)) == [0]
    out = protocol.on_tick(5.0)
    assert _acks(out) == [mi.MISSION_OPERATION_CANCELLED]
    assert of_type(out, "STATUSTEXT")
    assert protocol.on_tick(6.0) == [] and protocol.items == ()


def test_activity_keeps_the_transfer_alive() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    protocol.on_message(_item(gcs, 0, *ROUTE[0]), 4.0)
    assert _requests(protocol.on_tick(8.0)) == [1]  # 4 s of silence only: still waiting
    assert _acks(protocol.on_tick(9.0)) == [mi.MISSION_OPERATION_CANCELLED]


def test_wrong_seq_is_ignored_and_repeated_count_restarts() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    assert protocol.on_message(_item(gcs, 1, *ROUTE[1]), 0.1) == []
    assert _requests(protocol.on_message(gcs.mission_count(1, 1, 2, 0), 0.2)) == [0]
    protocol.on_message(_item(gcs, 0, *ROUTE[0]), 0.3)
    assert protocol.on_message(_item(gcs, 0, *ROUTE[0]), 0.35) == []  # duplicate of an old seq
    assert _acks(protocol.on_message(_item(gcs, 1, *ROUTE[1]), 0.4)) == [mi.MISSION_ACCEPTED]


def test_repeated_last_item_gets_the_ack_again() -> None:
    protocol, gcs = _protocol(), Gcs()
    _upload(protocol, gcs, ROUTE[:2])
    assert _acks(protocol.on_message(_item(gcs, 1, *ROUTE[1]), 1.0)) == [mi.MISSION_ACCEPTED]
    assert protocol.version == 1  # not stored twice
    assert protocol.on_message(_item(gcs, 0, *ROUTE[0]), 1.1) == []
    assert protocol.on_message(_item(Gcs(246, 190), 1, *ROUTE[1]), 1.2) == []  # another partner: no ACK


def test_second_partner_mid_transfer_gets_error() -> None:
    protocol, first, second = _protocol(), Gcs(), Gcs(246, 191)
    protocol.on_message(first.mission_count(1, 1, 2, 0), 0.0)
    out = protocol.on_message(second.mission_count(1, 1, 5, 0), 0.1)
    assert _acks(out) == [mi.MISSION_ERROR] and out[0].msg.target_system == 246
    protocol.on_message(_item(first, 0, *ROUTE[0]), 0.2)
    assert _acks(protocol.on_message(_item(first, 1, *ROUTE[1]), 0.3)) == [mi.MISSION_ACCEPTED]


def test_no_space_empty_mission_and_clear() -> None:
    protocol, gcs = _protocol(max_items=3), Gcs()
    out = protocol.on_message(gcs.mission_count(1, 1, 4, 0), 0.0)
    assert _acks(out) == [mi.MISSION_NO_SPACE] and of_type(out, "STATUSTEXT")
    _upload(protocol, gcs, ROUTE[:3])
    assert len(protocol.items) == 3
    assert _acks(protocol.on_message(gcs.mission_count(1, 1, 0, 0), 1.0)) == [mi.MISSION_ACCEPTED]
    assert protocol.items == ()
    _upload(protocol, gcs, ROUTE[:2])
    assert _acks(protocol.on_message(gcs.mission_clear_all(1, 1, 0), 2.0)) == [mi.MISSION_ACCEPTED]
    assert protocol.items == ()


def test_upload_is_atomic_when_an_item_is_refused() -> None:
    protocol, gcs = _protocol(), Gcs()
    _upload(protocol, gcs, ROUTE[:2])
    before = protocol.items
    protocol.on_message(gcs.mission_count(1, 1, 2, 0), 1.0)
    protocol.on_message(_item(gcs, 0, *ROUTE[0]), 1.1)
    out = protocol.on_message(_item(gcs, 1, 3.0, 2.0, 3.0, command=31000), 1.2)
    assert _acks(out) == [mi.MISSION_UNSUPPORTED]
    assert protocol.items == before


@pytest.mark.parametrize("frame", [0, 3, 5, 6, 10, 11])
def test_accepted_frames(frame: int) -> None:
    protocol, gcs = _protocol(), Gcs()
    offset = SC.home.alt_amsl_m if frame in (0, 5) else 0.0
    protocol.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    protocol.on_message(_item(gcs, 0, 2.0, 2.0, 3.0 + offset, frame=frame), 0.0)
    assert _acks(protocol.on_message(_item(gcs, 1, 3.0, 2.0, 3.0 + offset, frame=frame), 0.0)) == [mi.MISSION_ACCEPTED]
    assert mi.item_enu_m(protocol.items[1], FRAMES) == pytest.approx((3.0, 2.0, 3.0), abs=0.01)


def test_unsupported_frame_and_out_of_fence_item() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 1, 0), 0.0)
    assert _acks(protocol.on_message(_item(gcs, 0, 2.0, 2.0, 3.0, frame=1), 0.0)) == [mi.MISSION_UNSUPPORTED_FRAME]
    protocol.on_message(gcs.mission_count(1, 1, 1, 0), 0.0)
    out = protocol.on_message(_item(gcs, 0, 2.0, 2.0, 30.0), 0.0)
    assert _acks(out) == [mi.MISSION_INVALID]
    assert "outside fence" in of_type(out, "STATUSTEXT")[0].text


def test_too_steep_leg_refused_naming_item_and_angle() -> None:
    protocol, gcs = _protocol(), Gcs()
    out = _upload(protocol, gcs, [(2.0, 2.0, 3.0), (3.0, 2.0, 3.2), (4.0, 2.0, 5.0)])
    assert _acks(out) == [mi.MISSION_INVALID]
    text = of_type(out, "STATUSTEXT")[0].text
    assert text.startswith("Mission refused: item 2: climb 60.") and text.endswith("deg > max 45")
    assert protocol.items == ()


def test_sharp_turn_refused_naming_item_and_angle() -> None:
    protocol, gcs = _protocol(), Gcs()
    out = _upload(protocol, gcs, [(2.0, 2.0, 3.0), (4.0, 2.0, 3.0), (3.0, 3.0, 3.0)])
    assert _acks(out) == [mi.MISSION_INVALID]
    text = of_type(out, "STATUSTEXT")[0].text
    assert text.startswith("Mission refused: item 1: turn 135.") and text.endswith("deg > max 90")


def test_takeoff_and_land_legs_are_exempt() -> None:
    gcs = Gcs()
    lat, lon = _latlon(2.0, 2.0)
    items = [
        gcs.mission_item_int(1, 1, 0, 3, 22, 0, 1, 0, 0, 0, 0, lat, lon, 3.0, 0),
        _item(gcs, 1, 3.0, 2.0, 3.2),
        _item(gcs, 2, 4.0, 2.2, 3.4),
        gcs.mission_item_int(1, 1, 3, 3, 21, 0, 1, 0, 0, 0, 0, *_latlon(4.0, 2.2), 0.0, 0),
    ]
    protocol = _protocol()
    protocol.on_message(gcs.mission_count(1, 1, 4, 0), 0.0)
    for msg in items:
        out = protocol.on_message(msg, 0.0)
    assert _acks(out) == [mi.MISSION_ACCEPTED]


def test_download_answers_pipelined_and_legacy_requests_without_final_ack() -> None:
    protocol, gcs = _protocol(), Gcs()
    _upload(protocol, gcs, ROUTE)
    count = of_type(protocol.on_message(gcs.mission_request_list(1, 1, 0), 1.0), "MISSION_COUNT")
    assert count[0].count == 4
    replies = []
    for seq in (0, 1, 2, 1, 3):
        replies += of_type(protocol.on_message(gcs.mission_request_int(1, 1, seq, 0), 1.0), "MISSION_ITEM_INT")
    assert [r.seq for r in replies] == [0, 1, 2, 1, 3]
    lat, lon = _latlon(*ROUTE[2][:2])
    assert (replies[2].x, replies[2].y, replies[2].z) == (lat, lon, pytest.approx(ROUTE[2][2]))
    legacy = of_type(protocol.on_message(gcs.mission_request(1, 1, 2, 0), 1.0), "MISSION_ITEM")
    assert legacy[0].x == pytest.approx(lat * 1e-7) and legacy[0].frame == 3
    assert _acks(protocol.on_message(gcs.mission_request_int(1, 1, 9, 0), 1.0)) == [mi.MISSION_INVALID_SEQUENCE]
    _upload(protocol, gcs, ROUTE[:2], t=2.0)  # a new upload works although the download was never ACKed
    assert len(protocol.items) == 2


def test_plan_types_without_checks_are_not_supported() -> None:
    protocol, gcs = _protocol(), Gcs()  # built with mission checks only: fence and rally are refused
    assert _acks(protocol.on_message(gcs.mission_count(1, 1, 3, 1), 0.0)) == [mi.MISSION_UNSUPPORTED]
    assert of_type(protocol.on_message(gcs.mission_request_list(1, 1, 2), 0.0), "MISSION_COUNT")[0].count == 0


def test_messages_for_another_system_are_ignored() -> None:
    protocol, gcs = _protocol(), Gcs()
    assert protocol.on_message(gcs.mission_count(7, 1, 3, 0), 0.0) == []


def test_autopilot_reports_mission_current_after_upload() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    ap.on_message(gcs.mission_count(1, 1, 2, 0), 0.0)
    ap.on_message(_item(gcs, 0, *ROUTE[0]), 0.0)
    ap.on_message(_item(gcs, 1, *ROUTE[1]), 0.0)
    out = ap.on_tick(ap.dt_s)
    current = of_type(out, "MISSION_CURRENT")
    assert current and (current[0].seq, current[0].total, current[0].mission_state) == (0, 2, 2)


def _climb_route(angle_deg: float, spacing_m: float = 0.3, count: int = 8) -> list[tuple[float, float, float]]:
    rise = spacing_m * math.tan(math.radians(angle_deg))
    return [(2.0 + spacing_m * k, 2.0 + 0.1 * k, 3.0 + rise * k) for k in range(count)]


def test_a_leg_planned_exactly_at_the_limit_survives_dege7_rounding() -> None:
    gcs = Gcs()
    assert mi.quantisation_m(FRAMES) == pytest.approx(0.0134, abs=0.0005)
    at_limit = _upload(_protocol(), gcs, _climb_route(45.0 - 1e-9))
    assert _acks(at_limit) == [mi.MISSION_ACCEPTED]
    over = _upload(_protocol(), gcs, _climb_route(48.0))
    assert _acks(over) == [mi.MISSION_INVALID]


def test_dense_arc_at_the_turn_limit_is_accepted_and_beyond_refused() -> None:
    gcs = Gcs()
    for turn_deg, accepted in ((89.999, True), (93.0, False)):
        points = [(2.0, 2.0, 3.0), (2.3, 2.0, 3.0)]
        heading = math.radians(turn_deg)
        points.append((2.3 + 0.3 * math.cos(heading), 2.0 + 0.3 * math.sin(heading), 3.0))
        result = _acks(_upload(_protocol(), gcs, points))
        assert result == ([mi.MISSION_ACCEPTED] if accepted else [mi.MISSION_INVALID]), turn_deg


def test_takeoff_at_the_current_position_above_the_fence_is_refused() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 1, 0), 0.0)
    out = protocol.on_message(gcs.mission_item_int(1, 1, 0, 3, 22, 0, 1, 0, 0, 0, 0, 0, 0, 50.0, 0), 0.0)
    assert _acks(out) == [mi.MISSION_INVALID]
    protocol.on_message(gcs.mission_count(1, 1, 1, 0), 0.0)
    out = protocol.on_message(gcs.mission_item_int(1, 1, 0, 3, 22, 0, 1, 0, 0, 0, 0, 0, 0, 5.0, 0), 0.0)
    assert _acks(out) == [mi.MISSION_ACCEPTED]


def test_mission_result_numbers_are_the_common_xml_ones() -> None:
    expected = {
        "MISSION_ACCEPTED": 0, "MISSION_ERROR": 1, "MISSION_UNSUPPORTED_FRAME": 2, "MISSION_UNSUPPORTED": 3,
        "MISSION_NO_SPACE": 4, "MISSION_INVALID": 5, "MISSION_INVALID_PARAM5_X": 10, "MISSION_INVALID_PARAM6_Y": 11,
        "MISSION_INVALID_PARAM7": 12, "MISSION_INVALID_SEQUENCE": 13, "MISSION_DENIED": 14,
        "MISSION_OPERATION_CANCELLED": 15,
    }  # fmt: skip
    assert {name: getattr(mi, name) for name in expected} == expected


def test_bad_latitude_is_invalid_param5_x() -> None:
    protocol, gcs = _protocol(), Gcs()
    protocol.on_message(gcs.mission_count(1, 1, 1, 0), 0.0)
    _, lon = _latlon(2.0, 2.0)
    out = protocol.on_message(gcs.mission_item_int(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, 950_000_000, lon, 3.0, 0), 0.0)
    assert _acks(out) == [10]


def test_a_ground_level_home_item_and_a_waypoint_above_it_are_not_a_steep_leg() -> None:
    protocol, gcs = _protocol(), Gcs()
    lat, lon = _latlon(2.0, 2.0)
    home = gcs.mission_item_int(1, 1, 0, 0, 16, 1, 1, 0, 0, 0, 0, lat, lon, SC.home.alt_amsl_m, 0)
    protocol.on_message(gcs.mission_count(1, 1, 3, 0), 0.0)
    protocol.on_message(home, 0.0)
    protocol.on_message(_item(gcs, 1, 2.0, 2.0, 3.0), 0.0)
    assert _acks(protocol.on_message(_item(gcs, 2, 3.0, 2.0, 3.2), 0.0)) == [mi.MISSION_ACCEPTED]
    # but the same vertical leg in the air is refused
    out = _upload(_protocol(), gcs, [(2.0, 2.0, 3.0), (2.0, 2.0, 6.0)])
    assert _acks(out) == [mi.MISSION_INVALID]
