"""Against independent implementations: MAVSDK's MissionRawServer as the vehicle, MAVSDK's .plan importer."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.mission_raw_server import MissionRawServerAsync

from tests.vehicle_link.plans import PLAN_300
from tests.vehicle_link.relay import free_udp_port
from vehicle_link.export import to_qgc_plan_text
from vehicle_link.link import VehicleLink
from vehicle_link.mission_item import MissionItem
from vehicle_link.plan_file import load_plan
from vehicle_link.plan_mission import plan_to_mission
from vehicle_link.transport import MavutilTransport


def _same(ours: MissionItem, theirs: Any) -> bool:
    floats = zip(
        (ours.param1, ours.param2, ours.param3, ours.param4, ours.z_m),
        (theirs.param1, theirs.param2, theirs.param3, theirs.param4, theirs.z),
        strict=True,
    )
    return (
        (ours.seq, ours.frame, ours.command, ours.autocontinue, ours.x_dege7, ours.y_dege7)
        == (theirs.seq, theirs.frame, theirs.command, theirs.autocontinue, theirs.x, theirs.y)
        and theirs.mission_type == 0
        and all((math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-6 * max(1.0, abs(a)) for a, b in floats)
    )


@pytest.mark.timeout(60)
def test_plan_uploads_to_mavsdk_mission_raw_server() -> None:
    items = plan_to_mission(load_plan(PLAN_300))

    async def scenario() -> tuple[list[Any], list[MissionItem]]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        vehicle = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        try:
            await vehicle.add_any_connection(f"udpout://127.0.0.1:{ground.local_port}")
            server = MissionRawServerAsync(await vehicle.server_component(0))
            incoming = server.subscribe_incoming_mission()
            first = asyncio.ensure_future(anext(incoming))
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=10)
                await link.upload_mission(items)
                _result, received = await asyncio.wait_for(first, 10)
                back = await link.download_mission()
            await incoming.aclose()
            return list(received.mission_items), back
        finally:
            vehicle.destroy()

    received, back = asyncio.run(scenario())
    assert len(received) == 301 and all(_same(a, b) for a, b in zip(items, received, strict=True))
    assert [i.command for i in received].count(22) == 1 and [i.command for i in received].count(16) == 299
    assert len(back) == 301 and all(a.same_content(b) for a, b in zip(items, back, strict=True))


@pytest.mark.timeout(60)
def test_qgc_plan_export_imports_into_mavsdk(tmp_path: Path) -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan)
    path = tmp_path / "mission.plan"
    path.write_text(to_qgc_plan_text(plan, items))

    async def scenario() -> Any:
        port = free_udp_port()
        vehicle = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        ground = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await ground.add_any_connection(f"udpin://127.0.0.1:{port}")
            await vehicle.add_any_connection(f"udpout://127.0.0.1:{port}")
            drone = await ground.first_autopilot(timeout_s=10.0)
            assert drone is not None
            return await MissionRawAsync(drone).import_qgroundcontrol_mission(str(path))
        finally:
            ground.destroy()
            vehicle.destroy()

    imported = asyncio.run(scenario())
    mission = list(imported.mission_items)
    assert len(mission) == 301 and all(_same(a, b) for a, b in zip(items, mission, strict=True))
    fence = list(imported.geofence_items)
    assert len(fence) == 4 and all(f.command == 5001 and f.mission_type == 1 for f in fence)
