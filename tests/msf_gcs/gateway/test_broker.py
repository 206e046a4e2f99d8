"""The mission broker against a scripted GCS and a stand-in vehicle link (no sockets): answers, timing, progress."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from msf_gcs.gateway import BrokerOptions, MissionBroker
from planners import Scenario, load_scenario
from tests.conftest import SCENARIOS
from tests.msf_gcs.gateway.fake_link import FakeLink, GcsSide
from tests.msf_gcs.gateway.helpers import map4, sparse_mission, waypoint
from tests.vehicle_link.mav_nodes import Node
from vehicle_link import MissionItem, MissionRejected, MissionTimeout, Role, ServerTimings, parse_frame

EXECUTOR = ThreadPoolExecutor(2)


def item_frame(gcs: Node, item: MissionItem) -> bytes:
    return gcs.frame(
        "mission_item_int", 1, 1, item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x_dege7, item.y_dege7, item.z_m, 0,
    )  # fmt: skip


def run(
    body: Callable[[MissionBroker, FakeLink, GcsSide], Awaitable[None]],
    *,
    scenario: Scenario | None = None,
    link: FakeLink | None = None,
    options: BrokerOptions | None = None,
) -> list[Any]:
    missions: list[Any] = []

    async def main() -> None:
        gcs = GcsSide()
        fake = link or FakeLink()
        broker = MissionBroker(
            scenario=scenario or map4(), executor=EXECUTOR, link=fake, send=gcs.sink(),  # type: ignore[arg-type]
            options=options or BrokerOptions(tick_s=0.01), on_mission=missions.append,
        )  # fmt: skip
        broker.start()
        await broker.ready()
        try:
            await body(broker, fake, gcs)
        finally:
            await broker.stop()

    asyncio.run(main())
    return missions


async def upload(broker: MissionBroker, gcs: GcsSide, items: list[MissionItem], timeout_s: float = 20.0) -> Any:
    """Play the GCS: COUNT, every requested item, until a MISSION_ACK addressed to it."""
    broker.on_frame(gcs.node.frame("mission_count", 1, 1, len(items), 0))
    answered: set[int] = set()
    deadline = asyncio.get_running_loop().time() + timeout_s
    while asyncio.get_running_loop().time() < deadline:
        for msg in gcs.of_type("MISSION_REQUEST_INT"):
            if msg.seq not in answered:
                answered.add(msg.seq)
                broker.on_frame(item_frame(gcs.node, items[msg.seq]))
        acks = gcs.of_type("MISSION_ACK")
        if acks:
            return acks[-1]
        await asyncio.sleep(0.005)
    raise TimeoutError("no MISSION_ACK")


def test_an_upload_is_answered_with_the_vehicles_ack_after_the_dense_mission_is_stored() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        items = sparse_mission(broker.scenario)
        ack = await upload(broker, gcs, items)
        assert ack.type == 0 and (ack.target_system, ack.target_component) == (255, 190)
        assert len(link.uploads) == 1 and link.stored == link.uploads[0] and len(link.stored) > 3 * len(items)
        [summary] = gcs.texts()
        assert summary.startswith(f"msf: {len(items)} wp -> {len(link.stored)} items, ")
        assert broker.active is not None
        assert all(a.same_content(b) for a, b in zip(broker.server.items, items, strict=True))

    missions = run(body)
    assert [m.state for m in missions] == ["accepted"] * len(missions) and missions[-1].source == "gcs:255/190"


def test_the_broker_speaks_as_the_autopilot_and_its_texts_come_from_component_195() -> None:
    async def body(broker: MissionBroker, _link: FakeLink, gcs: GcsSide) -> None:
        await upload(broker, gcs, sparse_mission(broker.scenario))
        await asyncio.sleep(1.1)
        senders = {(m.get_type(), m.get_srcSystem(), m.get_srcComponent()) for m in gcs.received}
        assert ("MISSION_REQUEST_INT", 1, 1) in senders and ("MISSION_ACK", 1, 1) in senders
        assert ("STATUSTEXT", 1, 195) in senders and ("HEARTBEAT", 1, 195) in senders
        [beat, *_] = gcs.of_type("HEARTBEAT")
        assert (beat.type, beat.autopilot) == (18, 8)

    run(body)


def test_no_vehicle_link_is_refused_at_the_count() -> None:
    link = FakeLink()
    link.connected = False

    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        ack = await upload(broker, gcs, sparse_mission(broker.scenario))
        assert ack.type == 1 and gcs.texts() == ["msf: no vehicle link"] and link.uploads == []

    run(body, link=link)


def walled_pocket() -> Scenario:
    """paper-map1's bounds with a closed hollow box: free inside x, y 5..11, z 3..9, walls 1 m thick."""
    data: dict[str, Any] = json.loads((SCENARIOS / "paper-map1.json").read_text())
    walls = [([4, 4, 2], [12, 12, 3]), ([4, 4, 9], [12, 12, 10]), ([4, 4, 2], [5, 12, 10]), ([11, 4, 2], [12, 12, 10]),
             ([4, 4, 2], [12, 5, 10]), ([4, 11, 2], [12, 12, 10])]  # fmt: skip
    data["obstacles"] = [{"type": "box", "min": lo, "max": hi} for lo, hi in walls]
    return load_scenario(data)


def test_a_leg_without_a_path_is_refused_with_invalid_naming_the_leg() -> None:
    sc = walled_pocket()
    items = [waypoint(sc, 0, (2.0, 2.0, 5.0), command=22), waypoint(sc, 1, (15.0, 15.0, 6.0)),
             waypoint(sc, 2, (8.0, 8.0, 6.0))]  # fmt: skip

    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        ack = await upload(broker, gcs, items)
        assert ack.type == 5 and gcs.texts() == ["msf: no path wp1->wp2"] and link.uploads == []

    missions = run(body, scenario=sc)
    assert missions[-1].state == "rejected" and missions[-1].result == 5


@pytest.mark.parametrize(
    ("error", "result", "text"),
    [
        (MissionRejected(4), 4, "msf: {n} dense items > vehicle"),
        (MissionRejected(5), 5, "msf: vehicle refused: INVALID"),
        (MissionTimeout("waiting for the first request", 5.0), 1, "msf: vehicle upload failed: timeout"),
    ],
)
def test_the_vehicles_failure_is_the_gcss_answer(error: BaseException, result: int, text: str) -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        ack = await upload(broker, gcs, sparse_mission(broker.scenario))
        assert ack.type == result and gcs.texts() == [text.format(n=len(link.uploads[0]))]
        assert link.stored == [] and broker.active is None and broker.server.items == ()

    run(body, link=FakeLink(error=error))


def test_acknowledged_once_planned_the_gcs_hears_the_vehicles_outcome_by_statustext() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        ack = await upload(broker, gcs, sparse_mission(broker.scenario))
        assert ack.type == 0 and link.stored == []  # the vehicle is still being uploaded to
        assert gcs.texts()[0].startswith("msf: planned 7 wp -> ")
        await asyncio.sleep(0.6)
        assert gcs.texts()[1] == f"msf: vehicle has {len(link.stored)} items" and len(gcs.of_type("MISSION_ACK")) == 1

    run(body, link=FakeLink(delay_s=0.4), options=BrokerOptions(ack="planned", tick_s=0.01))


def test_a_held_upload_keeps_the_gcs_waiting_and_at_the_limit_cancels_the_vehicle_upload() -> None:
    timings = ServerTimings(ack_hold_max_s=1.5, keepalive_s=0.4)

    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        items = sparse_mission(broker.scenario)
        ack = await upload(broker, gcs, items)
        assert ack.type == 1 and "msf: vehicle upload failed: timeout" in gcs.texts()
        last = [m for m in gcs.of_type("MISSION_REQUEST_INT") if m.seq == len(items) - 1]
        assert len(last) >= 3  # the item request, then keep-alive repeats every 0.4 s
        await asyncio.sleep(0.05)
        assert link.cancelled == 1 and link.stored == []

    missions = run(body, link=FakeLink(delay_s=30.0), options=BrokerOptions(timings=timings, tick_s=0.01))
    assert missions[-1].state == "failed"


def test_a_second_gcs_is_busy_while_the_vehicle_upload_of_the_first_runs() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        await upload(broker, gcs, sparse_mission(broker.scenario))
        other = Node(245, 190)
        broker.on_frame(other.frame("mission_count", 1, 1, 3, 0))
        busy = [m for m in gcs.of_type("MISSION_ACK") if m.target_system == 245]
        assert busy[0].type == 1 and gcs.texts()[-1] == "msf: busy (vehicle upload running)"

    run(body, link=FakeLink(delay_s=1.0), options=BrokerOptions(ack="planned", tick_s=0.01))


def test_progress_is_translated_to_the_gcss_own_waypoints() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        items = sparse_mission(broker.scenario)
        await upload(broker, gcs, items)
        active = broker.active
        assert active is not None
        vehicle = Node(1, 1)
        gcs.received.clear()
        for seq in range(len(active.items)):
            current = vehicle.frame("mission_current", seq, len(active.items), 3, 0)
            assert broker.wants_progress(parse_frame(current), "vehicle", Role.VEHICLE)  # type: ignore[arg-type]
            broker.on_frame(current)
            broker.on_frame(vehicle.frame("mission_item_reached", seq))
        currents = [m.seq for m in gcs.of_type("MISSION_CURRENT")]
        assert currents == sorted(currents) and set(currents) == set(range(len(items)))
        assert {m.total for m in gcs.of_type("MISSION_CURRENT")} == {len(items)}
        assert [m.seq for m in gcs.of_type("MISSION_ITEM_REACHED")] == list(range(len(items)))
        other = vehicle.frame("mission_current", 0, 3, 3, 0)  # someone else's mission now
        assert not broker.wants_progress(parse_frame(other), "vehicle", Role.VEHICLE)  # type: ignore[arg-type]
        assert broker.active is None

    run(body)


def test_only_mission_type_mission_addressed_to_the_autopilot_is_diverted() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        qgc = Node(255, 190)

        def wants(raw: bytes, role: Role = Role.GCS) -> bool:
            frame = parse_frame(raw)
            assert frame is not None
            return broker.wants(frame, "gcs0", role)

        assert wants(qgc.frame("mission_count", 1, 1, 3, 0))
        assert wants(qgc.frame("mission_count", 1, 0, 3, 0))
        assert not wants(qgc.frame("mission_count", 1, 1, 3, 1))  # fence passes through
        assert not wants(qgc.frame("mission_count", 1, 1, 3, 2))  # rally passes through
        assert not wants(qgc.frame("mission_count", 1, 100, 3, 0))  # a camera's
        assert not wants(qgc.frame("mission_count", 2, 1, 3, 0))  # another vehicle's
        assert not wants(qgc.frame("mission_count", 1, 1, 3, 0), Role.SERVICE)
        assert not wants(qgc.frame("mission_request_list", 1, 1, 0))  # nothing brokered: the vehicle answers
        assert not wants(qgc.frame("command_long", 1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        await upload(broker, gcs, sparse_mission(broker.scenario))
        assert wants(qgc.frame("mission_request_list", 1, 1, 0)) and wants(qgc.frame("mission_set_current", 1, 1, 2))

    run(body)


def test_set_current_to_a_sparse_waypoint_starts_its_leg_on_the_vehicle() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        await upload(broker, gcs, sparse_mission(broker.scenario))
        active = broker.active
        assert active is not None
        broker.on_frame(gcs.node.frame("mission_set_current", 1, 1, 3))
        [sent] = link.sent
        assert sent.get_type() == "MISSION_SET_CURRENT" and sent.seq == active.first_dense(3)
        assert active.sparse_of_dense[sent.seq] == 3 and active.sparse_of_dense[sent.seq - 1] == 2
        command = gcs.node.frame("command_long", 1, 1, 224, 0, 5, 0, 0, 0, 0, 0, 0)
        assert broker.wants(parse_frame(command), "gcs0", Role.GCS)  # type: ignore[arg-type]
        broker.on_frame(command)
        broker.on_frame(gcs.node.frame("command_long", 1, 1, 224, 0, 99, 0, 0, 0, 0, 0, 0))
        assert [m.seq for m in link.sent[1:]] == [active.first_dense(5)]
        acks = gcs.of_type("COMMAND_ACK")
        assert [(a.command, a.result, a.target_system, a.get_srcComponent()) for a in acks] == [
            (224, 0, 255, 1),
            (224, 2, 255, 1),
        ]

    run(body)


def test_clear_all_clears_the_vehicle_and_forgets_the_brokered_mission() -> None:
    async def body(broker: MissionBroker, link: FakeLink, gcs: GcsSide) -> None:
        await upload(broker, gcs, sparse_mission(broker.scenario))
        gcs.received.clear()
        broker.on_frame(gcs.node.frame("mission_clear_all", 1, 1, 0))
        await asyncio.sleep(0.05)
        [ack] = gcs.of_type("MISSION_ACK")
        assert ack.type == 0 and link.cleared == 1 and broker.active is None

    run(body)


def test_an_upload_before_the_world_is_built_is_refused_as_starting() -> None:
    async def main() -> None:
        gcs, link = GcsSide(), FakeLink()
        broker = MissionBroker(scenario=map4(), executor=EXECUTOR, link=link, send=gcs.sink())  # type: ignore[arg-type]
        broker.start()
        broker.on_frame(gcs.node.frame("mission_count", 1, 1, 3, 0))  # before the first await: the world is not there
        await broker.ready()
        assert [a.type for a in gcs.of_type("MISSION_ACK")] == [1] and gcs.texts() == ["msf: planner starting"]
        await broker.stop()

    asyncio.run(main())
