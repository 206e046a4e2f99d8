"""The GCS-facing mission server, scripted message by message (MAVSDK's test style: named after behaviour)."""

from __future__ import annotations

import math
from typing import Any

from tests.vehicle_link.mav_nodes import Node
from vehicle_link.mission_item import MissionItem
from vehicle_link.mission_server import (
    ClearRequested,
    MissionServer,
    Rejection,
    ServerTimings,
    UploadEnded,
    UploadReceived,
)

QGC = (255, 190)


def waypoint(seq: int, lat_dege7: int = 473977420, lon_dege7: int = 85455940, z_m: float = 5.0) -> MissionItem:
    return MissionItem(
        seq=seq, frame=3, command=16, param2=0.5, param4=math.nan, x_dege7=lat_dege7, y_dege7=lon_dege7, z_m=z_m
    )


def item_message(gcs: Node, item: MissionItem) -> Any:
    return gcs.message(
        "mission_item_int", 1, 1, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x_dege7, item.y_dege7, item.z_m, 0,
    )  # fmt: skip


def kinds(out: list[Any]) -> list[str]:
    return [m.get_type() for m in out]


def server(**kwargs: Any) -> MissionServer:
    return MissionServer(check_item=kwargs.pop("check_item", lambda _item, _count: None), **kwargs)


def upload_all(s: MissionServer, gcs: Node, items: list[MissionItem], now_s: float = 0.0) -> list[Any]:
    out = s.on_message(gcs.message("mission_count", 1, 1, len(items), 0), now_s)
    for item in items:
        assert kinds(out) == ["MISSION_REQUEST_INT"] and out[0].seq == item.seq
        assert (out[0].target_system, out[0].target_component) == (gcs.mav.srcSystem, gcs.mav.srcComponent)
        out = s.on_message(item_message(gcs, item), now_s)
    return out


def test_upload_requests_every_item_in_order_then_holds_the_final_ack() -> None:
    s, gcs = server(), Node(*QGC)
    items = [waypoint(i, z_m=3.0 + i) for i in range(4)]
    assert upload_all(s, gcs, items) == []
    [request] = s.take_requests()
    assert isinstance(request, UploadReceived) and request.partner == QGC
    assert all(a.same_content(b) for a, b in zip(request.items, items, strict=True))
    assert s.busy and s.holding == QGC


def test_finish_sends_the_final_ack_and_the_statustext() -> None:
    s, gcs = server(), Node(*QGC)
    upload_all(s, gcs, [waypoint(0), waypoint(1)])
    out = s.finish(QGC, 0, 1.0, "msf: 2 wp -> 40 items, 71.3 m")
    assert kinds(out) == ["MISSION_ACK", "STATUSTEXT"]
    assert out[0].type == 0 and (out[0].target_system, out[0].target_component) == QGC
    assert out[1].text == "msf: 2 wp -> 40 items, 71.3 m" and out[1].severity == 6
    assert not s.busy


def test_a_silent_gcs_gets_the_missing_item_requested_again_after_250_ms() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 2, 0), 0.0)
    s.on_message(item_message(gcs, waypoint(0)), 0.1)
    assert s.on_tick(0.3) == []
    [again] = s.on_tick(0.36)
    assert again.get_type() == "MISSION_REQUEST_INT" and again.seq == 1


def test_a_held_upload_keeps_the_gcs_waiting_with_the_last_request_every_half_second() -> None:
    s, gcs = server(), Node(*QGC)
    upload_all(s, gcs, [waypoint(0), waypoint(1), waypoint(2)], now_s=0.0)
    sent = [m for t in range(1, 451) for m in s.on_tick(t * 0.01)]  # 4.5 s of ticks
    assert kinds(sent) == ["MISSION_REQUEST_INT"] * 9 and {m.seq for m in sent} == {2}
    assert s.on_message(item_message(gcs, waypoint(2)), 4.6) == []  # QGC answers with the item again: still held


def test_a_held_upload_gets_error_after_the_hold_limit_and_the_owner_hears_of_it() -> None:
    s, gcs = server(timings=ServerTimings(ack_hold_max_s=3.0)), Node(*QGC)
    upload_all(s, gcs, [waypoint(0)])
    s.take_requests()
    out = [m for t in range(1, 400) for m in s.on_tick(t * 0.01)]
    assert kinds(out)[-2:] == ["MISSION_ACK", "STATUSTEXT"] and out[-2].type == 1
    assert out[-1].text == "msf: no result within 3 s"
    assert s.take_requests() == [UploadEnded(QGC, "ack_hold")]
    assert s.finish(QGC, 0, 5.0) == []  # the vehicle's late answer goes nowhere


def test_an_item_refused_by_the_checker_ends_the_upload_with_its_result_and_text() -> None:
    def check(item: MissionItem, _count: int) -> Rejection | None:
        return Rejection(10, f"msf: wp {item.seq} in obstacle (0.2 < 0.5 m)") if item.seq == 1 else None

    s, gcs = server(check_item=check), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 3, 0), 0.0)
    s.on_message(item_message(gcs, waypoint(0)), 0.0)
    out = s.on_message(item_message(gcs, waypoint(1)), 0.0)
    assert kinds(out) == ["MISSION_ACK", "STATUSTEXT"] and out[0].type == 10
    assert out[1].text == "msf: wp 1 in obstacle (0.2 < 0.5 m)" and out[1].severity == 3
    assert not s.busy and s.take_requests() == []


def test_more_items_than_the_limit_get_no_space() -> None:
    s, gcs = server(max_items=100), Node(*QGC)
    out = s.on_message(gcs.message("mission_count", 1, 1, 101, 0), 0.0)
    assert kinds(out) == ["MISSION_ACK", "STATUSTEXT"] and out[0].type == 4
    assert out[1].text == "msf: at most 100 waypoints" and not s.busy


def test_a_second_gcs_during_an_upload_gets_error_and_busy() -> None:
    s, qgc, mavsdk = server(), Node(*QGC), Node(245, 190)
    s.on_message(qgc.message("mission_count", 1, 1, 2, 0), 0.0)
    out = s.on_message(mavsdk.message("mission_count", 1, 1, 2, 0), 0.1)
    assert kinds(out) == ["MISSION_ACK", "STATUSTEXT"] and out[0].type == 1
    assert (out[0].target_system, out[0].target_component) == (245, 190)
    assert out[1].text == "msf: busy (upload from 255/190)"
    assert kinds(s.on_message(item_message(qgc, waypoint(0)), 0.2)) == ["MISSION_REQUEST_INT"]  # first goes on


def test_a_count_the_owner_refuses_is_answered_with_its_reason() -> None:
    s, gcs = server(admit=lambda _partner, _count: Rejection(1, "msf: no vehicle link")), Node(*QGC)
    out = s.on_message(gcs.message("mission_count", 1, 1, 2, 0), 0.0)
    assert out[0].type == 1 and out[1].text == "msf: no vehicle link" and not s.busy


def test_a_gcs_that_stops_mid_transfer_is_abandoned_after_the_inactivity_timeout() -> None:
    s, qgc = server(), Node(*QGC)
    s.on_message(qgc.message("mission_count", 1, 1, 3, 0), 0.0)
    s.on_message(item_message(qgc, waypoint(0)), 0.1)
    requests = [m for t in range(1, 520) for m in s.on_tick(0.1 + t * 0.01)]
    assert kinds(requests) == ["MISSION_REQUEST_INT"] * len(requests) and len(requests) >= 15
    assert s.take_requests() == [UploadEnded(QGC, "timeout")] and not s.busy
    other = Node(245, 190)
    assert kinds(s.on_message(other.message("mission_count", 1, 1, 1, 0), 5.3)) == ["MISSION_REQUEST_INT"]


def test_a_mission_ack_from_the_gcs_cancels_its_upload() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 3, 0), 0.0)
    assert s.on_message(gcs.message("mission_ack", 1, 1, 15, 0), 0.1) == []
    assert s.take_requests() == [UploadEnded(QGC, "cancelled")] and not s.busy


def test_the_last_item_arriving_again_after_the_ack_gets_the_same_ack_again() -> None:
    s, gcs = server(), Node(*QGC)
    upload_all(s, gcs, [waypoint(0), waypoint(1)])
    s.finish(QGC, 0, 0.5)
    [ack] = s.on_message(item_message(gcs, waypoint(1)), 1.0)
    assert ack.get_type() == "MISSION_ACK" and ack.type == 0
    assert s.on_message(item_message(gcs, waypoint(0)), 1.1) == []
    assert s.on_message(item_message(gcs, waypoint(1)), 9.0) == []  # long after: a stray item, no answer


def test_a_count_from_the_same_gcs_restarts_its_upload() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 3, 0), 0.0)
    s.on_message(item_message(gcs, waypoint(0)), 0.0)
    [request] = s.on_message(gcs.message("mission_count", 1, 1, 2, 0), 0.1)
    assert request.seq == 0
    upload_all(s, gcs, [waypoint(0), waypoint(1)], 0.2)
    [received] = s.take_requests()
    assert isinstance(received, UploadReceived) and len(received.items) == 2


def test_out_of_order_and_repeated_items_are_ignored_until_the_right_one_comes() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 3, 0), 0.0)
    s.on_message(item_message(gcs, waypoint(0)), 0.0)
    assert s.on_message(item_message(gcs, waypoint(2)), 0.0) == []
    assert s.on_message(item_message(gcs, waypoint(0)), 0.0) == []
    [request] = s.on_message(item_message(gcs, waypoint(1)), 0.0)
    assert request.seq == 2


def test_a_float_mission_item_is_answered_with_mission_request_from_then_on() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 2, 0), 0.0)
    legacy = gcs.message("mission_item", 1, 1, 0, 3, 16, 0, 1, 0, 0.5, 0, math.nan, 47.397742, 8.545594, 5.0, 0)
    [request] = s.on_message(legacy, 0.0)
    assert request.get_type() == "MISSION_REQUEST" and request.seq == 1
    s.on_message(gcs.message("mission_item", 1, 1, 1, 3, 16, 0, 1, 0, 0.5, 0, math.nan, 47.3978, 8.5457, 6.0, 0), 0)
    [received] = s.take_requests()
    assert isinstance(received, UploadReceived)
    assert (
        abs(received.items[0].x_dege7 - 473977420) <= 40
    )  # float32 degrees: 3.8e-6 deg a step and received.items[1].z_m == 6.0


def test_a_float_item_with_a_latitude_that_is_not_a_number_gets_invalid_param5() -> None:
    s, gcs = server(), Node(*QGC)
    s.on_message(gcs.message("mission_count", 1, 1, 1, 0), 0.0)
    legacy = gcs.message("mission_item", 1, 1, 0, 3, 16, 0, 1, 0, 0.5, 0, 0, math.inf, 8.5, 5.0, 0)
    out = s.on_message(legacy, 0.0)
    assert out[0].type == 10 and "item 0" in out[1].text


def test_download_returns_the_served_items_in_any_order_and_any_number_of_times() -> None:
    s, gcs = server(), Node(*QGC)
    items = [waypoint(i, z_m=2.0 + i) for i in range(3)]
    s.set_mission(items)
    [count] = s.on_message(gcs.message("mission_request_list", 1, 1, 0), 0.0)
    assert count.get_type() == "MISSION_COUNT" and count.count == 3
    for seq in (2, 0, 1, 1):
        [reply] = s.on_message(gcs.message("mission_request_int", 1, 1, seq, 0), 0.0)
        assert reply.get_type() == "MISSION_ITEM_INT" and reply.seq == seq and reply.z == 2.0 + seq
        assert (reply.target_system, reply.target_component) == QGC
    assert s.on_message(gcs.message("mission_ack", 1, 1, 0, 0), 0.0) == []


def test_a_download_request_beyond_the_count_gets_invalid_sequence() -> None:
    s, gcs = server(), Node(*QGC)
    s.set_mission([waypoint(0)])
    [ack] = s.on_message(gcs.message("mission_request_int", 1, 1, 5, 0), 0.0)
    assert ack.get_type() == "MISSION_ACK" and ack.type == 13


def test_a_float_download_request_gets_a_float_mission_item() -> None:
    s, gcs = server(), Node(*QGC)
    s.set_mission([waypoint(0)])
    [reply] = s.on_message(gcs.message("mission_request", 1, 1, 0, 0), 0.0)
    assert reply.get_type() == "MISSION_ITEM" and abs(reply.x - 47.397742) < 1e-6


def test_clear_all_is_held_until_the_owner_answers() -> None:
    s, gcs = server(), Node(*QGC)
    assert s.on_message(gcs.message("mission_clear_all", 1, 1, 0), 0.0) == []
    assert s.on_message(gcs.message("mission_clear_all", 1, 1, 0), 0.2) == []  # a retry: still one request
    assert s.take_requests() == [ClearRequested(QGC)]
    [ack] = s.finish(QGC, 0, 0.3)
    assert ack.get_type() == "MISSION_ACK" and ack.type == 0


def test_a_count_of_zero_is_an_empty_upload_held_until_the_owner_answers() -> None:
    s, gcs = server(), Node(*QGC)
    assert s.on_message(gcs.message("mission_count", 1, 1, 0, 0), 0.0) == []
    assert s.take_requests() == [UploadReceived(QGC, ())]
    assert [m for t in range(1, 300) for m in s.on_tick(t * 0.01)] == []  # no "last item" to keep asking for
    assert s.finish(QGC, 0, 0.1)[0].type == 0


def test_fence_and_rally_transfers_are_not_served() -> None:
    s, gcs = server(), Node(*QGC)
    assert s.on_message(gcs.message("mission_count", 1, 1, 3, 1), 0.0) == []
    assert s.on_message(gcs.message("mission_request_list", 1, 1, 2), 0.0) == []
    assert not s.busy


def test_a_long_statustext_goes_in_chunks_of_50_characters_with_one_id() -> None:
    s = server()
    text = "msf: no path wp2->wp3 " + "x" * 70
    chunks = s.statustext(text, 3)
    assert len(chunks) == 2 and {c.id for c in chunks} == {chunks[0].id} and chunks[0].id != 0
    assert [c.chunk_seq for c in chunks] == [0, 1]
    assert b"".join(c.text if isinstance(c.text, bytes) else c.text.encode() for c in chunks) == text.encode()
