"""The router core, rule by rule (P1-P8 of ``../shared/design/service.md`` 1.2), plus mavlink-router's PING test."""

from __future__ import annotations

import pytest

from tests.vehicle_link.mav_nodes import Node
from vehicle_link.frames import parse_frame
from vehicle_link.router import ChannelOptions, Divert, Role, Router, RouterConfig

GCS = ChannelOptions(role=Role.GCS)
VEHICLE = ChannelOptions(role=Role.VEHICLE)


def router(*channels: tuple[str, ChannelOptions], config: RouterConfig | None = None) -> Router:
    r = Router(config)
    for name, options in channels:
        r.add_channel(name, options)
    return r


def destinations(out: list[tuple[str, bytes]]) -> list[str]:
    return sorted(name for name, _ in out)


def three_gcs() -> Router:
    return router(("a", GCS), ("b", GCS), ("c", GCS))


def test_a_broadcast_reaches_every_other_channel_and_never_its_source() -> None:
    r = three_gcs()
    out = r.on_frame("a", Node(255, 190).heartbeat(), 0.0)
    assert destinations(out) == ["b", "c"]
    assert r.counters("a").rx == 1 and r.counters("b").tx == 1 and r.counters("a").tx == 0


def test_an_addressed_frame_goes_only_where_its_target_was_seen() -> None:
    r = three_gcs()
    vehicle, gcs = Node(1, 1), Node(255, 190)
    r.on_frame("b", vehicle.heartbeat(autopilot=True), 0.0)
    out = r.on_frame("a", gcs.ping(0, (1, 1)), 0.1)
    assert destinations(out) == ["b"]


def test_a_frame_to_a_target_not_seen_yet_goes_nowhere_and_is_counted() -> None:
    r = three_gcs()
    out = r.on_frame("a", Node(255, 190).ping(0, (100, 1)), 0.0)
    assert out == []
    assert r.counters("a").unroutable == 1


def test_a_frame_to_component_zero_reaches_every_channel_with_that_system() -> None:
    r = three_gcs()
    r.on_frame("b", Node(1, 1).heartbeat(autopilot=True), 0.0)
    r.on_frame("c", Node(1, 100).frame("heartbeat", 30, 8, 0, 0, 4, 3), 0.0)  # a camera of system 1
    out = r.on_frame("a", Node(255, 190).ping(0, (1, 0)), 0.1)
    assert destinations(out) == ["b", "c"]


def test_a_frame_never_goes_to_a_channel_where_its_sender_lives() -> None:
    r = three_gcs()
    gcs = Node(255, 190)
    r.on_frame("a", gcs.heartbeat(), 0.0)
    r.on_frame("b", gcs.heartbeat(), 5.0)  # the address moves to b once a has been quiet for conflict_hold_s
    out = r.on_frame("b", gcs.heartbeat(), 5.5)
    assert destinations(out) == ["a", "c"]
    r2 = router(("a", GCS), ("b", ChannelOptions(role=Role.GCS, group="radios")), ("c", GCS))
    r2.add_channel("d", ChannelOptions(role=Role.GCS, group="radios"))
    vehicle = Node(1, 1)
    r2.on_frame("b", vehicle.heartbeat(autopilot=True), 0.0)
    out = r2.on_frame("d", vehicle.heartbeat(autopilot=True), 0.0)  # the next frame arrives on a parallel link
    assert destinations(out) == ["a", "c"]  # never back to b, where 1/1 lives


def test_forwarded_bytes_are_identical_signed_frames_included() -> None:
    r = three_gcs()
    signed = Node(255, 190, key=bytes(range(32))).heartbeat()
    frame = parse_frame(signed)
    assert frame is not None and frame.signed
    out = r.on_frame("a", signed, 0.0)
    assert [raw for _, raw in out] == [signed, signed]


def test_a_message_id_the_dialect_does_not_know_is_forwarded_as_a_broadcast() -> None:
    # msgid 0xABCDE with a payload whose CRC nobody here can check
    raw = bytes([0xFD, 4, 0, 0, 7, 42, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0x12, 0x34])
    r = three_gcs()
    out = r.on_frame("a", raw, 0.0)
    assert destinations(out) == ["b", "c"] and out[0][1] == raw


def test_a_frame_with_a_wrong_crc_is_dropped_and_counted() -> None:
    raw = bytearray(Node(255, 190).heartbeat())
    raw[-1] ^= 0xFF
    r = three_gcs()
    assert r.on_frame("a", bytes(raw), 0.0) == []
    assert r.counters("a").bad == 1 and r.counters("a").rx == 0


@pytest.mark.parametrize("cut", [1, 5, 11])
def test_a_truncated_frame_is_dropped_and_counted(cut: int) -> None:
    raw = Node(255, 190).heartbeat()
    r = three_gcs()
    assert r.on_frame("a", raw[:-cut], 0.0) == []
    assert r.counters("a").bad == 1


def test_an_unknown_incompatibility_flag_is_dropped() -> None:
    raw = bytearray(Node(255, 190).heartbeat())
    raw[2] |= 0x02
    r = three_gcs()
    assert r.on_frame("a", bytes(raw), 0.0) == []


def test_a_stream_with_garbage_and_corrupt_frames_still_yields_every_good_frame() -> None:
    gcs = Node(255, 190)
    good = [gcs.ping(i, (0, 0)) for i in range(4)]
    corrupt = bytearray(gcs.ping(9, (0, 0)))
    corrupt[12] ^= 0x55
    stream = b"\x00\xfd\x09garbage" + good[0] + bytes(corrupt) + good[1] + b"\xfe\x03" + good[2] + good[3]
    r = three_gcs()
    out = []
    for i in range(0, len(stream), 7):  # TCP delivers in arbitrary pieces
        out += r.on_bytes("a", stream[i : i + 7], 0.0)
    assert [raw for name, raw in out if name == "b"] == good
    assert r.counters("a").bad >= 1


def test_a_copy_from_a_second_path_within_the_window_is_dropped() -> None:
    r = router(
        ("radio1", ChannelOptions(role=Role.VEHICLE, group="v")),
        ("radio2", ChannelOptions(role=Role.VEHICLE, group="v")),
        ("gcs", GCS),
    )
    raw = Node(1, 1).heartbeat(autopilot=True)
    assert destinations(r.on_frame("radio1", raw, 0.0)) == ["gcs"]
    assert r.on_frame("radio2", raw, 0.3) == []
    assert r.counters("radio2").duplicates == 1


def test_one_hertz_heartbeats_are_never_dropped_as_duplicates() -> None:
    r = three_gcs()
    vehicle = Node(1, 1)
    forwarded = sum(len(r.on_frame("a", vehicle.heartbeat(autopilot=True), t * 1.0)) for t in range(600))
    assert forwarded == 1200 and r.counters("a").duplicates == 0


def test_the_same_bytes_after_the_window_are_forwarded_again() -> None:
    r = router(("a", GCS), ("b", GCS), config=RouterConfig(dedup_window_s=0.5))
    raw = Node(255, 190).heartbeat()
    assert len(r.on_frame("a", raw, 0.0)) == 1
    assert len(r.on_frame("a", raw, 0.49)) == 0
    assert len(r.on_frame("a", raw, 1.0)) == 1


def test_routes_expire_after_the_idle_time() -> None:
    r = router(("a", GCS), ("b", GCS), config=RouterConfig(route_expiry_s=30.0))
    r.on_frame("b", Node(1, 1).heartbeat(autopilot=True), 0.0)
    gcs = Node(255, 190)
    assert destinations(r.on_frame("a", gcs.ping(0, (1, 1)), 29.0)) == ["b"]
    assert r.on_frame("a", gcs.ping(1, (1, 1)), 31.0) == []
    assert r.routes("b") == set()


def test_a_reboot_clears_the_routes_of_that_system() -> None:
    r = three_gcs()
    vehicle, camera = Node(1, 1), Node(1, 100)
    r.on_frame("b", vehicle.frame("system_time", 0, 50_000), 0.0)
    r.on_frame("c", camera.heartbeat(), 0.0)
    r.on_frame("b", vehicle.frame("system_time", 0, 100), 1.0)  # time_boot_ms went backwards
    assert r.routes("b") == {(1, 1)}
    assert r.routes("c") == set()


def test_a_gcs_claiming_the_vehicle_system_id_is_dropped_and_reported() -> None:
    r = router(("vehicle", VEHICLE), ("gcs", GCS), ("other", GCS))
    r.on_frame("vehicle", Node(1, 1).heartbeat(autopilot=True), 0.0)
    impostor = Node(1, 1)
    for t in range(5):
        assert r.on_frame("gcs", impostor.frame("command_long", 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), t * 0.1) == []
    assert r.counters("gcs").spoofed == 5
    assert [(e.kind, e.channel, e.address) for e in r.events] == [("spoofing", "gcs", (1, 1))]
    assert r.vehicle_systems == {1}


def test_the_same_address_on_two_channels_is_a_conflict_reported_once() -> None:
    r = three_gcs()
    qgc_a, qgc_b = Node(255, 190), Node(255, 190)
    r.on_frame("a", qgc_a.heartbeat(), 0.0)
    for t in (0.5, 1.0, 1.5):
        assert r.on_frame("b", qgc_b.heartbeat(), t) == []
        r.on_frame("a", qgc_a.heartbeat(), t)
    assert r.counters("b").conflicts == 3
    assert [(e.kind, e.channel) for e in r.events] == [("address_conflict", "b")]


def test_an_address_moves_when_its_first_channel_has_gone_quiet() -> None:
    r = three_gcs()
    qgc = Node(255, 190)
    r.on_frame("a", qgc.heartbeat(), 0.0)
    assert destinations(r.on_frame("b", qgc.heartbeat(), 3.5)) == ["a", "c"]  # QGC restarted on a new port
    assert r.routes("a") == set() and r.routes("b") == {(255, 190)}


def test_filters_drop_message_ids_in_and_out() -> None:
    r = router(
        ("gcs", ChannelOptions(role=Role.GCS, block_in=frozenset({66}))),
        ("vehicle", ChannelOptions(role=Role.VEHICLE, block_out=frozenset({0}))),
        ("log", GCS),
    )
    gcs = Node(255, 190)
    assert r.on_frame("gcs", gcs.frame("request_data_stream", 1, 1, 0, 4, 1), 0.0) == []
    assert r.counters("gcs").filtered == 1
    assert destinations(r.on_frame("gcs", gcs.heartbeat(), 0.0)) == ["log"]


def test_a_divert_sends_matching_frames_to_the_service_channel_instead() -> None:
    r = router(
        ("vehicle", VEHICLE), ("gcs", GCS), ("broker", ChannelOptions(role=Role.SERVICE, learn=False, routed=False))
    )
    r.add_divert(
        Divert(match=lambda f, _c, role: role is Role.GCS and f.msgid == 44, to="broker", instead_of=frozenset(Role))
    )
    r.on_frame("vehicle", Node(1, 1).heartbeat(autopilot=True), 0.0)
    gcs = Node(255, 190)
    assert destinations(r.on_frame("gcs", gcs.frame("mission_count", 1, 1, 3, 0), 0.1)) == ["broker"]
    assert destinations(r.on_frame("gcs", gcs.heartbeat(), 0.2)) == ["vehicle"]  # broker is not routed
    assert r.counters("gcs").diverted == 1


def test_a_service_channel_may_answer_as_the_autopilot_to_gcs_channels_only() -> None:
    r = router(
        ("vehicle", VEHICLE), ("gcs", GCS), ("broker", ChannelOptions(role=Role.SERVICE, learn=False, routed=False))
    )
    r.on_frame("vehicle", Node(1, 1).heartbeat(autopilot=True), 0.0)
    r.on_frame("gcs", Node(255, 190).heartbeat(), 0.0)
    as_autopilot = Node(1, 1)
    reply = as_autopilot.frame("mission_request_int", 255, 190, 0, 0)
    assert destinations(r.on_frame("broker", reply, 0.1, only_roles=frozenset({Role.GCS}))) == ["gcs"]
    status = Node(1, 195).frame("statustext", 6, b"msf: hello", 0, 0)
    assert destinations(r.on_frame("broker", status, 0.1, only_roles=frozenset({Role.GCS}))) == ["gcs"]
    assert r.events == type(r.events)() and r.routes("vehicle") == {(1, 1)}


# -- mavlink-router tests/routing_test.py @c20337b, ported to the sans-I/O core ----------------------------------


def test_mavlink_router_ping_scenario_exact_counts() -> None:
    """Two PING senders (one broadcast, one to 100/1) and two receivers that answer every ping, 10 pings each
    at 2 Hz, the addressed sender 0.2 s ahead: mavlink-router's expected counts exactly."""
    r = router(("sender0", GCS), ("sender100", GCS), ("receiver100", GCS), ("receiver101", GCS))
    nodes = {"sender0": Node(1, 1), "sender100": Node(2, 1), "receiver100": Node(100, 1), "receiver101": Node(101, 1)}
    received: dict[str, list[object]] = {name: [] for name in nodes}
    targets = {"sender0": (0, 0), "sender100": (100, 1)}

    def deliver(out: list[tuple[str, bytes]], now_s: float) -> None:
        for name, raw in out:
            msg = nodes[name].decode(raw)
            if name.startswith("sender"):
                if msg.target_system != 0:  # senders discard broadcast pings, as in the original
                    received[name].append(msg)
                continue
            received[name].append(msg)
            assert msg.target_system in (0, nodes[name].mav.srcSystem)
            reply = nodes[name].ping(msg.seq, (msg.get_srcSystem(), msg.get_srcComponent()), int(now_s * 1e6))
            deliver(r.on_frame(name, reply, now_s), now_s)

    schedule = sorted(
        [(i * 0.5, "sender100", i) for i in range(10)] + [(0.2 + i * 0.5, "sender0", i) for i in range(10)]
    )
    for now_s, sender, i in schedule:
        deliver(r.on_frame(sender, nodes[sender].ping(i, targets[sender], int(now_s * 1e6)), now_s), now_s)

    assert len(received["sender0"]) == 20
    assert len(received["sender100"]) == 9
    assert len(received["receiver101"]) == 10
    assert len(received["receiver100"]) == 19
    assert all(m.get_srcSystem() == 100 for m in received["sender100"])  # type: ignore[attr-defined]


# -- signing per channel ---------------------------------------------------------------------------------------

KEY = bytes(range(32))
OFFSET_S = 3.5e8  # about 2026 on the signing clock


def signed_router() -> Router:
    return router(
        ("gcs", ChannelOptions(role=Role.GCS, key=KEY, link_id=7)),
        ("vehicle", VEHICLE),
        config=RouterConfig(signing_offset_s=OFFSET_S),
    )


def signed_node(system: int, component: int) -> Node:
    node = Node(system, component, key=KEY)
    node.mav.signing.timestamp = int(OFFSET_S * 1e5)
    return node


def test_a_keyed_channel_drops_unsigned_wrongly_signed_and_replayed_frames() -> None:
    r = signed_router()
    assert r.on_frame("gcs", Node(255, 190).heartbeat(), 0.0) == []
    stranger = Node(255, 190, key=bytes(32))
    assert r.on_frame("gcs", stranger.heartbeat(), 0.1) == []
    good = signed_node(255, 190).heartbeat()
    assert [raw for _, raw in r.on_frame("gcs", good, 0.2)] == [good]  # forwarded as signed, byte for byte
    assert r.on_frame("gcs", good, 2.0) == []  # the same signature again, after the dedup window: a replay
    assert r.counters("gcs").unsigned == 3 and r.counters("gcs").rx == 4


def test_frames_towards_a_keyed_channel_are_signed_for_it() -> None:
    r = signed_router()
    r.on_frame("gcs", signed_node(255, 190).heartbeat(), 0.0)
    vehicle = Node(1, 1)
    vehicle_heartbeat = vehicle.heartbeat(autopilot=True)
    [(name, raw)] = r.on_frame("vehicle", vehicle_heartbeat, 1.0)
    frame = parse_frame(raw)
    assert name == "gcs" and frame is not None and frame.signed and raw[-13] == 7
    receiver = Node(0, 0, key=KEY)
    receiver.decoder.signing.secret_key = KEY
    receiver.decoder.signing.timestamp = int(OFFSET_S * 1e5)
    msg = receiver.decode(raw)  # pymavlink checks the signature (it raises on a bad one)
    assert msg.get_type() == "HEARTBEAT" and raw[:2] == vehicle_heartbeat[:2] and raw[3:-15] == vehicle_heartbeat[3:-2]
    [(_, second)] = r.on_frame("vehicle", vehicle.heartbeat(autopilot=True), 1.0)
    assert int.from_bytes(second[-12:-6], "little") > int.from_bytes(raw[-12:-6], "little")  # timestamps rise


def test_an_unknown_message_id_cannot_be_signed_and_does_not_reach_a_keyed_channel() -> None:
    r = signed_router()
    raw = bytes([0xFD, 4, 0, 0, 7, 42, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0x12, 0x34])
    assert r.on_frame("vehicle", raw, 0.0) == []
    assert r.counters("gcs").filtered == 1
