"""The gateway in-process between the simulator and GCS clients over loopback sockets (acceptance A1, A4, A6, A7).

The simulator's stored mission is always read over its own direct link, never through the gateway.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from tests.msf_gcs.gateway.helpers import (
    Setup,
    clearance_report,
    map4,
    running,
    sparse_mission,
    stored_mission,
    waypoint,
)
from tests.msf_gcs.gateway.qgc import QgcClient
from vehicle_link import MissionItem
from vehicle_link.mavlink import dialect

R_SAFE_M = 0.5


async def qgc(setup: Setup, index: int = 0) -> QgcClient:
    client = QgcClient(f"tcp:127.0.0.1:{setup.port(index)}")
    await asyncio.to_thread(client.wait_heartbeat)
    return client


def contains(stored: list[MissionItem], sparse: list[MissionItem]) -> bool:
    """Every sparse position item is in the stored mission, exactly (degE7 and altitude), in order."""
    positions = [(i.x_dege7, i.y_dege7, i.z_m) for i in stored]
    at = 0
    for item in sparse:
        key = (item.x_dege7, item.y_dege7, item.z_m)
        if key not in positions[at:]:
            return False
        at = positions.index(key, at) + 1
    return True


@pytest.mark.timeout(90)
def test_a_qgc_client_through_tcpin_gets_its_mission_planned_clear_and_reads_back_what_it_sent(tmp_path: Path) -> None:
    sparse = sparse_mission(map4())
    rally = [replace(waypoint(map4(), 0, (30.5, 30.5, 10.0)), command=5100, param2=0.0, mission_type=2)]

    async def main() -> None:
        async with running(tmp_path) as setup:
            client = await qgc(setup)
            try:
                result = await asyncio.to_thread(client.upload, sparse)
                back = await asyncio.to_thread(client.download)
                rally_result = await asyncio.to_thread(client.upload, rally, 2)  # rally passes through
            finally:
                client.close()
            stored = await stored_mission(setup.direct_port)
            stored_rally = await stored_mission(setup.direct_port, mission_type=2)
            assert rally_result.ack_type == 0 and rally_result.statustext == []  # the vehicle's own ACK
            assert len(stored_rally) == 1 and stored_rally[0].same_content(rally[0])
            assert result.ack_type == 0, result
            assert result.statustext[0].startswith(f"msf: 7 wp -> {len(stored)} items, ")
            assert len(stored) > 3 * len(sparse) and contains(stored, sparse)
            assert clearance_report(stored, map4()) >= R_SAFE_M
            assert len(back) == len(sparse) and all(a.same_content(b) for a, b in zip(back, sparse, strict=True))
            record = setup.missions[-1]
            assert record.state == "accepted" and record.source == "gcs:255/190"
            assert all(a.same_content(b) for a, b in zip(stored, record.dense_items, strict=True))
            assert setup.gateway.router.counters("broker").tx > 0 and setup.gateway.events == []

    asyncio.run(main())


@pytest.mark.timeout(120)
def test_every_refusal_has_its_ack_type_and_text_and_leaves_the_stored_mission_alone(tmp_path: Path) -> None:
    sc = map4()
    good = sparse_mission(sc)
    nine = [waypoint(sc, 0, (2.0, 2.0, 5.5), command=22)] + [
        waypoint(sc, i, (2.0 + i * 0.4, 3.0, 6.0)) for i in range(1, 101)
    ]
    cases: list[tuple[list[MissionItem], int, str]] = [
        ([*good[:2], waypoint(sc, 2, (43.7, 25.5, 5.0)), *good[3:]], 10, "msf: wp 2 in obstacle (0.00 < 0.5 m)"),
        ([*good[:3], waypoint(sc, 3, (63.0, 20.0, 5.0)), *good[4:]], 11, "msf: wp 3 outside map (east 63.0 > 50 m)"),
        ([*good[:1], replace(good[1], frame=10), *good[2:]], 2, "msf: item 1: frame 10 unsupported"),
        ([*good[:2], replace(good[2], command=112), *good[3:]], 3, "msf: item 2: cmd 112 unsupported"),
        (nine, 4, "msf: at most 100 waypoints"),
        ([*good[:-1], MissionItem(seq=6, frame=2, command=20)], 5, "msf: turn at wp 5 "),
    ]

    async def main() -> None:
        async with running(tmp_path) as setup:
            client = await qgc(setup)
            try:
                assert (await asyncio.to_thread(client.upload, good)).ack_type == 0
                before = await stored_mission(setup.direct_port)
                for items, result, text in cases:
                    answer = await asyncio.to_thread(client.upload, items)
                    assert answer.ack_type == result, (text, answer)
                    assert any(t.startswith(text) for t in answer.statustext), (text, answer.statustext)
                after = await stored_mission(setup.direct_port)
                back = await asyncio.to_thread(client.download)
            finally:
                client.close()
            assert len(after) == len(before) and all(a.same_content(b) for a, b in zip(after, before, strict=True))
            assert all(a.same_content(b) for a, b in zip(back, good, strict=True))  # still the accepted one

    asyncio.run(main())


def _stall(port: int) -> Any:
    """A GCS that sends MISSION_COUNT and the first item, then goes silent."""
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, source_component=190)
    conn.mav = dialect.MAVLink(conn, srcSystem=255, srcComponent=190)
    conn.mav.heartbeat_send(6, 8, 0, 0, 4)
    conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
    items = sparse_mission(map4())
    conn.mav.mission_count_send(1, 1, len(items), 0)
    request = conn.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=10)
    assert request is not None and request.seq == 0
    from vehicle_link.mission_item import item_to_message

    conn.mav.send(item_to_message(items[0], 1, 1))
    conn.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=10)
    return conn


@pytest.mark.timeout(90)
def test_a_second_gcs_mid_upload_is_busy_and_a_gcs_that_stops_is_dropped_after_5_s(tmp_path: Path) -> None:
    async def main() -> None:
        async with running(tmp_path) as setup:
            stalled = await asyncio.to_thread(_stall, setup.port(0))
            other = QgcClient(f"udpout:127.0.0.1:{setup.port(1)}", system=245, component=190)
            try:
                await asyncio.to_thread(other.wait_heartbeat)
                busy = await asyncio.to_thread(other.upload, sparse_mission(map4()))
                assert busy.ack_type == 1 and "msf: busy (upload from 255/190)" in busy.statustext
                start = time.monotonic()
                while setup.gateway.broker is not None and setup.gateway.broker.server.busy:
                    await asyncio.sleep(0.1)
                assert time.monotonic() - start < 7.0
                assert (await asyncio.to_thread(other.upload, sparse_mission(map4()))).ack_type == 0
            finally:
                other.close()
                stalled.close()

    asyncio.run(main())


@pytest.mark.timeout(150)
@pytest.mark.parametrize("seed", [3, 11])
def test_through_30_percent_loss_on_the_vehicle_side_the_planned_mission_arrives_whole(
    tmp_path: Path, seed: int
) -> None:
    sparse = sparse_mission(map4())

    async def main() -> None:
        async with running(tmp_path, lossy_seed=seed) as setup:
            client = await qgc(setup)
            try:
                result = await asyncio.to_thread(client.upload, sparse)
            finally:
                client.close()
            assert result.ack_type == 0, result
            record = setup.missions[-1]
            stored = await stored_mission(setup.direct_port)
            assert len(stored) == len(record.dense_items)
            assert all(a.same_content(b) for a, b in zip(stored, record.dense_items, strict=True))

    asyncio.run(main())


@pytest.mark.timeout(150)
def test_flying_the_brokered_mission_the_gcs_sees_its_own_waypoints_reached_in_order_once_each(
    tmp_path: Path,
) -> None:
    sparse = sparse_mission(map4())

    async def main() -> None:
        log = tmp_path / "flight.jsonl"
        async with running(tmp_path, speedup=5.0, sim_log=log) as setup:
            client = await qgc(setup)
            try:
                assert (await asyncio.to_thread(client.upload, sparse)).ack_type == 0
                currents, reached = await asyncio.to_thread(_fly, client, len(sparse))
            finally:
                client.close()
            assert currents == sorted(currents) and set(currents) <= set(range(len(sparse)))
            assert set(currents) >= set(range(1, len(sparse)))
            assert reached == list(range(len(sparse)))
        events = [json.loads(line).get("event") for line in log.read_text().splitlines()]
        assert "collision" not in events and "landed" in events

    asyncio.run(main())


def _fly(client: QgcClient, count: int, timeout_s: float = 100.0) -> tuple[list[int], list[int]]:
    """Arm, start the mission (MAV_CMD_MISSION_START) and record MISSION_CURRENT / MISSION_ITEM_REACHED."""
    mav = client.conn.mav
    mav.command_long_send(client.target, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    mav.command_long_send(client.target, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0)
    currents: list[int] = []
    reached: list[int] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (not reached or reached[-1] != count - 1):
        msg = client.conn.recv_match(type=["MISSION_CURRENT", "MISSION_ITEM_REACHED"], blocking=True, timeout=0.5)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_CURRENT":
            currents.append(int(msg.seq))
        else:
            reached.append(int(msg.seq))
    return currents, reached
