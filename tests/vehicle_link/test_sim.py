"""Against the project's simulator over loopback UDP: the acceptance test of issue 4.

The simulator runs in-process in a thread with ``speedup`` (its re-request and abort timers are in simulation
time); our link's timings are scaled down to match. MAVSDK reads the result over a second, clean link.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

from tests.vehicle_link.plans import PLAN_300, PLAN_MAP4_REAL, plan_dict
from tests.vehicle_link.relay import LossyRelay, free_udp_port
from tests.vehicle_link.sim_helpers import running_sim
from vehicle_link.errors import CommandError, MissionRejected
from vehicle_link.link import VehicleLink
from vehicle_link.mission_item import MissionItem, MissionType
from vehicle_link.offboard import PositionTargetNed
from vehicle_link.plan_file import load_plan
from vehicle_link.plan_mission import MissionOptions, enu_to_geodetic, geodetic_to_enu, plan_to_mission
from vehicle_link.transfer import TransferTimings
from vehicle_link.transport import MavutilTransport

# the simulator (at SPEEDUP 5) re-requests after 250 ms of simulation time = 50 ms wall at 5x
SIM_TIMINGS = TransferTimings(retry_s=0.05, request_retry_s=0.05, inactivity_timeout_s=5.0)


async def _mavsdk_download(port: int) -> list[Any]:
    ground = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await ground.add_any_connection(f"udpin://127.0.0.1:{port}")
        drone = await ground.first_autopilot(timeout_s=20.0)
        assert drone is not None, "MAVSDK found no autopilot on the clean link"
        return list(await MissionRawAsync(drone).download_mission())
    finally:
        ground.destroy()


@pytest.mark.timeout(180)
def test_acceptance_300_points_through_30_percent_loss_read_back_by_mavsdk(tmp_path: Path) -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan)
    mavsdk_port = free_udp_port()  # MAVSDK binds it itself

    async def scenario() -> tuple[list[MissionItem], list[Any], Any]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        async with LossyRelay(("127.0.0.1", ground.local_port), loss=0.3, seed=4) as relay:
            urls = [f"udpout:127.0.0.1:{relay.vehicle_port}", f"udpout:127.0.0.1:{mavsdk_port}"]
            with running_sim(tmp_path, urls):
                async with VehicleLink(ground) as link:
                    await link.wait_vehicle(timeout_s=20)
                    await link.upload_mission(items, timings=SIM_TIMINGS)
                    ours = await link.download_mission(timings=SIM_TIMINGS)
                theirs = await _mavsdk_download(mavsdk_port)
            return ours, theirs, relay.stats

    ours, theirs, relay = asyncio.run(scenario())
    assert relay.dropped > 100 and relay.duplicated > 0
    assert len(ours) == len(items) and all(a.same_content(b) for a, b in zip(items, ours, strict=True))
    commands = [item.command for item in theirs]
    assert commands.count(22) == 1 and commands.count(16) == 299 and commands[0] == 22
    nav = [item for item in theirs if item.command in (16, 22)]
    assert [item.seq for item in nav] == sorted(item.seq for item in nav)
    for item, want in zip(nav, plan.path_enu_m, strict=True):
        east, north, _ = geodetic_to_enu(item.x / 1e7, item.y / 1e7, plan.home.alt_amsl_m + item.z, plan.home)
        assert item.frame == 3
        assert math.dist((east, north, item.z), want) <= 0.05


@pytest.mark.timeout(60)
def test_simulator_rejects_a_mission_outside_the_fence(tmp_path: Path) -> None:
    data = plan_dict(PLAN_300)
    data["path_enu_m"][5] = [500.0, 0.0, 5.0]
    from vehicle_link.plan_file import plan_from_dict

    items = plan_to_mission(plan_from_dict(data))

    async def scenario() -> MissionRejected:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"]):
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                with pytest.raises(MissionRejected) as info:
                    await link.upload_mission(items, timings=SIM_TIMINGS)
                return info.value

    rejected = asyncio.run(scenario())
    assert rejected.result != 0


@pytest.mark.timeout(60)
def test_commands_and_telemetry_against_the_simulator(tmp_path: Path) -> None:

    async def scenario() -> tuple[Any, Any, list[str]]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"]):
            async with VehicleLink(ground) as link:
                beat = await link.wait_vehicle(timeout_s=20)
                await asyncio.sleep(0.5)
                before = link.telemetry
                await link.arm()
                await link.takeoff()
                for _ in range(100):
                    await asyncio.sleep(0.05)
                    if link.telemetry.alt_rel_m > 0.5:
                        break
                after = link.telemetry
                with pytest.raises(CommandError) as info:
                    await link.command(31999)  # not a command the simulator knows
                assert info.value.result == 3  # UNSUPPORTED
                await link.set_px4_mode("hold")
                return beat, (before, after), [after.mode]

    beat, (before, after), _ = asyncio.run(scenario())
    assert (beat.system_id, beat.component_id, beat.autopilot, beat.vehicle_type) == (1, 1, 12, 2)
    assert not before.armed and after.armed
    assert after.alt_rel_m > 0.5 and after.mode in ("TAKEOFF", "HOLD")
    plan = load_plan(PLAN_300)
    spawn_lat, spawn_lon, _ = enu_to_geodetic(plan.path_enu_m[0][0], plan.path_enu_m[0][1], 0.0, plan.home)
    assert (before.home_lat_deg, before.home_lon_deg) == (
        pytest.approx(spawn_lat, abs=2e-7),
        pytest.approx(spawn_lon, abs=2e-7),
    )
    assert math.isfinite(after.lat_deg) and after.landed_state in (2, 3)


@pytest.mark.timeout(60)
def test_simulator_nack_for_a_bad_latitude_is_invalid_param5_x(tmp_path: Path) -> None:
    items = plan_to_mission(load_plan(PLAN_300))[:3]
    bad = MissionItem(seq=2, frame=3, command=16, x_dege7=950_000_000, y_dege7=items[2].y_dege7, z_m=5.0)

    async def scenario() -> MissionRejected:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"]):
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                with pytest.raises(MissionRejected) as info:
                    await link.upload_mission([*items[:2], bad], timings=SIM_TIMINGS)
                return info.value

    rejected = asyncio.run(scenario())
    assert (rejected.result, rejected.result_name) == (10, "INVALID_PARAM5_X")


async def _until(predicate: Any, timeout_s: float) -> bool:
    for _ in range(int(timeout_s / 0.02)):
        if predicate():
            return True
        await asyncio.sleep(0.02)
    return bool(predicate())


@pytest.mark.timeout(90)
def test_flies_a_real_plan_with_mission_progress_in_telemetry(tmp_path: Path) -> None:
    plan = load_plan(PLAN_MAP4_REAL)
    items = plan_to_mission(plan, MissionOptions(land_at_end=True))

    async def scenario() -> tuple[Any, Any]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"], plan_file=PLAN_MAP4_REAL, speedup=20.0):
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                await link.upload_mission(items, timings=SIM_TIMINGS)
                await link.arm()
                await link.set_px4_mode("mission")
                flying = await _until(lambda: link.telemetry.mission_seq >= 3, 30)
                middle = link.telemetry
                done = await _until(lambda: link.telemetry.last_reached_seq == len(items) - 1, 60)
                assert flying and done, link.telemetry
                return middle, link.telemetry

    middle, end = asyncio.run(scenario())
    assert middle.armed and middle.mode == "MISSION" and middle.mission_total == len(items)
    assert end.last_reached_seq == len(items) - 1 and end.mission_seq == len(items) - 1


@pytest.mark.timeout(60)
def test_offboard_streaming_against_the_simulator(tmp_path: Path) -> None:

    async def scenario() -> tuple[str, Any, str]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"], speedup=2.0):
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                with pytest.raises(CommandError):
                    await link.set_px4_mode("offboard")  # refused: no setpoints streaming yet
                await link.arm()
                streamer = link.start_offboard(PositionTargetNed(north_m=0.0, east_m=0.0, down_m=-3.0))
                await asyncio.sleep(0.3)
                await link.set_px4_mode("offboard")
                in_offboard = await _until(lambda: link.telemetry.mode == "OFFBOARD", 5)
                climbed = await _until(lambda: link.telemetry.pos_ned_m[2] < -1.0, 20)
                assert in_offboard and climbed, link.telemetry
                mode_while_streaming = link.telemetry.mode
                link.stop_offboard()
                failsafe = await _until(lambda: link.telemetry.mode != "OFFBOARD", 5)
                # what the vehicle cares about: no gap near COM_OF_LOSS_T (1 s); a loaded machine may stall 0.1 s
                assert failsafe and streamer.longest_gap_s < 0.5
                return mode_while_streaming, streamer.last_echo, link.telemetry.mode

    mode, echo, after = asyncio.run(scenario())
    assert mode == "OFFBOARD" and after in ("HOLD", "LAND", "RTL")
    assert echo is not None and echo.z == pytest.approx(-3.0) and echo.type_mask & 0b111 == 0


@pytest.mark.timeout(60)
def test_cancelled_upload_leaves_the_stored_mission_untouched(tmp_path: Path) -> None:
    first = plan_to_mission(load_plan(PLAN_300))[:5]
    second = plan_to_mission(load_plan(PLAN_300))

    async def scenario() -> tuple[list[MissionItem], list[Any]]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        port = ground.local_port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"]) as sim:
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                await link.upload_mission(first, timings=SIM_TIMINGS)
                progress: list[int] = []
                upload = asyncio.create_task(
                    link.upload_mission(second, timings=SIM_TIMINGS, progress=lambda s: progress.append(s.done))
                )
                while not progress or progress[-1] < 20:
                    await asyncio.sleep(0.005)
                upload.cancel()
                with pytest.raises(asyncio.CancelledError):
                    await upload
                await asyncio.sleep(0.2)
                stored = await link.download_mission(timings=SIM_TIMINGS)
                return stored, list(sim.history)

    stored, history = asyncio.run(scenario())
    assert len(stored) == 5 and all(a.same_content(b) for a, b in zip(first, stored, strict=True))
    assert any("cancelled by the partner" in str(event) for event in history)


@pytest.mark.timeout(60)
def test_fence_and_rally_transfers_against_the_simulator(tmp_path: Path) -> None:
    """Fence and rally plans round-trip (mission types kept); a polygon short of its vertex count is INVALID."""
    lat, lon = 473977420, 85455940
    vertices = [(lat, lon), (lat, lon + 300), (lat + 300, lon + 300)]
    fence = [
        MissionItem(seq=k, frame=0, command=5001, param1=3.0, x_dege7=x, y_dege7=y, mission_type=MissionType.FENCE)
        for k, (x, y) in enumerate(vertices)
    ]
    rally = [MissionItem(seq=0, frame=3, command=5100, x_dege7=lat + 50, y_dege7=lon + 50, mission_type=2)]

    async def scenario() -> tuple[MissionRejected, list[MissionItem], list[MissionItem]]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        with running_sim(tmp_path, [f"udpout:127.0.0.1:{ground.local_port}"]):
            async with VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=20)
                with pytest.raises(MissionRejected) as info:
                    await link.upload_mission(fence[:1], mission_type=MissionType.FENCE, timings=SIM_TIMINGS)
                await link.upload_mission(fence, mission_type=MissionType.FENCE, timings=SIM_TIMINGS)
                await link.upload_mission(rally, mission_type=MissionType.RALLY, timings=SIM_TIMINGS)
                fence_back = await link.download_mission(mission_type=MissionType.FENCE, timings=SIM_TIMINGS)
                rally_back = await link.download_mission(mission_type=MissionType.RALLY, timings=SIM_TIMINGS)
                return info.value, fence_back, rally_back

    rejected, fence_back, rally_back = asyncio.run(scenario())
    assert (rejected.result_name, rejected.mission_type) == ("INVALID", 1)
    assert len(fence_back) == 3 and all(a.same_content(b) for a, b in zip(fence, fence_back, strict=True))
    assert len(rally_back) == 1 and rally[0].same_content(rally_back[0])
