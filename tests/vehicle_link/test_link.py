"""The VehicleLink facade against the test vehicle: in memory, and over UDP through the lossy relay."""

from __future__ import annotations

import asyncio
import itertools
import math
from typing import Any

import pytest

from tests.vehicle_link.fake_vehicle import FakeVehicle
from tests.vehicle_link.plans import PLAN_300
from tests.vehicle_link.relay import LossyRelay
from vehicle_link.command import CommandTimings
from vehicle_link.errors import CommandTimeout, LinkError, LinkLost, MissionRejected, MissionTimeout, VehicleNotFound
from vehicle_link.heartbeat import HeartbeatTimings
from vehicle_link.link import LinkConfig, VehicleLink
from vehicle_link.mavlink import dialect
from vehicle_link.offboard import PositionTargetNed
from vehicle_link.plan_file import load_plan
from vehicle_link.plan_mission import plan_to_mission
from vehicle_link.transfer import TransferStats, TransferTimings
from vehicle_link.transport import MavutilTransport, memory_pair

FAST = TransferTimings(retry_s=0.02, request_retry_s=0.02, inactivity_timeout_s=3.0)


def _mission(n: int | None = None) -> list[Any]:
    items = plan_to_mission(load_plan(PLAN_300))
    return items if n is None else items[:n]


@pytest.mark.timeout(30)
def test_link_uploads_downloads_and_clears_in_memory() -> None:
    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        seen: list[int] = []
        async with FakeVehicle(vehicle_end) as vehicle, VehicleLink(ground) as link:
            beat = await link.wait_vehicle(timeout_s=5)
            assert (beat.system_id, beat.component_id, beat.autopilot) == (1, 1, 12)
            items = _mission()
            stats = await link.upload_mission(items, progress=lambda s: seen.append(s.done))
            assert stats.done == len(items) == 301 and vehicle.uploads_completed == 1
            assert [m.seq for m in vehicle.stored] == list(range(301))
            back = await link.download_mission()
            assert len(back) == 301 and all(a.same_content(b) for a, b in zip(items, back, strict=True))
            assert seen == sorted(seen) and seen[-1] == 301
            await link.clear_mission()
            assert vehicle.stored == [] and await link.download_mission() == []
            assert link.connected and link.telemetry.mode == "HOLD"

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_survives_deterministic_loss_in_memory() -> None:
    """Every third message each way is lost, the final ACKs included."""

    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        up, down = itertools.count(), itertools.count()
        ground.drop = lambda msg: msg.get_type() != "HEARTBEAT" and next(up) % 3 == 2
        vehicle_end.drop = lambda msg: msg.get_type() != "HEARTBEAT" and next(down) % 3 == 1
        async with FakeVehicle(vehicle_end, rerequest_s=0.02) as vehicle, VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=5)
            items = _mission(40)
            stats = await link.upload_mission(items, timings=FAST)
            assert stats.resends + stats.duplicates_received > 0
            assert [m.seq for m in vehicle.stored] == list(range(40))
            back = await link.download_mission(timings=FAST)
            assert all(a.same_content(b) for a, b in zip(items, back, strict=True)) and len(back) == 40

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_reports_rejection_and_timeouts() -> None:
    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        config = LinkConfig(command=CommandTimings(retry_s=0.02, attempts=3))
        vehicle = FakeVehicle(vehicle_end, reject_result=4, ignore_commands=True)
        async with vehicle, VehicleLink(ground, config) as link:
            await link.wait_vehicle(timeout_s=5)
            with pytest.raises(MissionRejected) as rejected:
                await link.upload_mission(_mission(3))
            assert rejected.value.result == 4 and rejected.value.result_name == "NO_SPACE"
            with pytest.raises(CommandTimeout) as timeout:
                await link.command(400, (1.0,))
            assert timeout.value.attempts == 3 and vehicle.commands == [400, 400, 400]
            vehicle.ignore_commands = False
            outcome = await link.command(400, (1.0,))
            assert outcome.ok

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_without_vehicle() -> None:
    async def scenario() -> None:
        ground, _vehicle_end = memory_pair()
        async with VehicleLink(ground) as link:
            with pytest.raises(VehicleNotFound):
                await link.wait_vehicle(timeout_s=0.1)
            with pytest.raises(LinkError, match="wait_vehicle"):
                await link.upload_mission(_mission(2))
        with pytest.raises(ValueError, match="255/190"):
            LinkConfig(system_id=255, component_id=190)

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_upload_times_out_when_the_vehicle_goes_silent() -> None:
    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        ground.drop = lambda msg: msg.get_type() == "MISSION_COUNT"
        async with FakeVehicle(vehicle_end), VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=5)
            with pytest.raises(MissionTimeout):
                await link.upload_mission(_mission(3), timings=TransferTimings(retry_s=0.05, inactivity_timeout_s=0.3))
            assert ground.sent.count("MISSION_COUNT") >= 3  # re-sent until the deadline (about 6 at this timing)

    asyncio.run(scenario())


def _udp_upload(items: list[Any], loss: float, seed: int) -> tuple[TransferStats, list[Any], list[Any], Any]:
    async def scenario() -> tuple[TransferStats, list[Any], list[Any], Any]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        async with LossyRelay(("127.0.0.1", ground.local_port), loss=loss, seed=seed) as relay:
            vehicle_end = MavutilTransport(f"udpout:127.0.0.1:{relay.vehicle_port}", system_id=1, component_id=1)
            async with FakeVehicle(vehicle_end, rerequest_s=0.02) as vehicle, VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=10)
                stats = await link.upload_mission(items, timings=FAST)
                back = await link.download_mission(timings=FAST)
                return stats, list(vehicle.stored), back, relay.stats

    return asyncio.run(scenario())


@pytest.mark.timeout(120)
def test_link_upload_through_a_30_percent_lossy_udp_relay() -> None:
    items = _mission(120)
    stats, stored, back, relay = _udp_upload(items, loss=0.3, seed=7)
    assert relay.dropped > 50 and relay.duplicated > 0 and relay.delayed > 0
    assert [m.seq for m in stored] == list(range(120))
    assert len(back) == 120 and all(a.same_content(b) for a, b in zip(items, back, strict=True))
    assert stats.done == 120


@pytest.mark.timeout(30)
def test_link_commands_offboard_and_link_lost() -> None:
    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        config = LinkConfig(heartbeat=HeartbeatTimings(period_s=0.1, lost_after_s=0.3))
        async with FakeVehicle(vehicle_end, heartbeat_s=0.05) as vehicle, VehicleLink(ground, config) as link:
            await link.wait_vehicle(timeout_s=5)
            await link.arm()
            await link.set_px4_mode("offboard")
            await link.takeoff()
            assert vehicle.commands == [400, 176, 22]
            assert vehicle.command_params[1][:3] == (1.0, 6.0, 0.0)
            with pytest.raises(ValueError, match="mode must be one of"):
                await link.set_px4_mode("sport")
            streamer = link.start_offboard(PositionTargetNed(north_m=1.0, east_m=0.0, down_m=-2.0), rate_hz=20.0)
            await asyncio.sleep(0.5)
            link.set_setpoint(PositionTargetNed(north_m=3.0, east_m=0.0, down_m=-2.0))
            await asyncio.sleep(0.1)
            link.stop_offboard()
            await asyncio.sleep(0.05)  # let the vehicle read what is already on its way
            received = len(vehicle.setpoints)
            assert received == streamer.sent and received >= 5  # periodic (the exact rate is tested scripted)
            assert vehicle.setpoints[-1].x == 3.0 and vehicle.setpoints[0].type_mask == 2552
            await asyncio.sleep(0.1)
            assert len(vehicle.setpoints) == received  # stopped means stopped
            vehicle.heartbeats_on = False
            await asyncio.sleep(0.5)
            assert not link.connected
            with pytest.raises(LinkLost):
                await link.arm()

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_over_tcp() -> None:
    async def scenario() -> int:
        ground = MavutilTransport("tcpin:127.0.0.1:0")  # the OS picks the port
        vehicle_end = MavutilTransport(f"tcp:127.0.0.1:{ground.local_port}", system_id=1, component_id=1)
        async with FakeVehicle(vehicle_end) as vehicle, VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=10)
            await link.upload_mission(_mission(50))
            assert len(await link.download_mission()) == 50
            return len(vehicle.stored)

    assert asyncio.run(scenario()) == 50


@pytest.mark.timeout(30)
def test_link_a_failing_progress_callback_ends_the_call_not_the_link() -> None:
    def broken(_stats: TransferStats) -> None:
        raise RuntimeError("display broke")

    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        async with FakeVehicle(vehicle_end), VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=5)
            with pytest.raises(LinkError, match="display broke"):
                await link.upload_mission(_mission(3), progress=broken)
            await link.upload_mission(_mission(3))  # the link still works
            assert len(await link.download_mission()) == 3

    asyncio.run(scenario())


@pytest.mark.timeout(30)
def test_link_only_the_allowlist_from_the_vehicle_changes_state() -> None:
    def inject(ground: Any, msg: Any, system_id: int) -> None:
        ground.deliver(bytes(msg.pack(dialect.MAVLink(None, srcSystem=system_id, srcComponent=1))))

    def position(lat_dege7: int) -> Any:
        return dialect.MAVLink_global_position_int_message(0, lat_dege7, 85455940, 498000, 10000, 0, 0, 0, 0)

    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        async with FakeVehicle(vehicle_end, heartbeat_s=30.0), VehicleLink(ground) as link:
            inject(ground, position(100), 1)  # before the vehicle's heartbeat: ignored
            await link.wait_vehicle(timeout_s=5)
            await asyncio.sleep(0.02)
            assert math.isnan(link.telemetry.lat_deg)
            inject(ground, position(473977420), 1)
            inject(ground, position(123), 7)  # another system
            inject(ground, dialect.MAVLink_heartbeat_message(2, 12, 129, 393216, 4, 3), 7)
            await asyncio.sleep(0.05)
            snap = link.telemetry
            assert snap.lat_deg == pytest.approx(47.397742) and snap.mode == "HOLD" and not snap.armed
            assert link.peer.target_system == 1

    asyncio.run(scenario())


@pytest.mark.timeout(120)
def test_link_back_to_back_transfers_through_the_lossy_relay() -> None:
    """Clear, upload, download, 20 times in a row at 30 % loss: late duplicates of one transfer's ACKs (the
    relay reorders) arrive during the next one and must not break it."""

    async def scenario() -> list[int]:
        ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
        async with LossyRelay(("127.0.0.1", ground.local_port), loss=0.3, seed=0) as relay:
            vehicle_end = MavutilTransport(f"udpout:127.0.0.1:{relay.vehicle_port}", system_id=1, component_id=1)
            async with FakeVehicle(vehicle_end, rerequest_s=0.02) as vehicle, VehicleLink(ground) as link:
                await link.wait_vehicle(timeout_s=10)
                sizes = []
                for cycle in range(20):
                    await link.clear_mission(timings=FAST)
                    await link.upload_mission(_mission(5 + cycle), timings=FAST)
                    sizes.append(len(await link.download_mission(timings=FAST)))
                assert vehicle.uploads_completed == 20
                return sizes

    assert asyncio.run(scenario()) == [5 + cycle for cycle in range(20)]


@pytest.mark.timeout(30)
def test_link_listeners_hear_what_the_link_accepts_and_can_be_removed() -> None:
    def inject(ground: Any, msg: Any, system_id: int) -> None:
        ground.deliver(bytes(msg.pack(dialect.MAVLink(None, srcSystem=system_id, srcComponent=1))))

    position = dialect.MAVLink_global_position_int_message(0, 473977420, 85455940, 498000, 10000, 0, 0, 0, 0)

    async def scenario() -> None:
        ground, vehicle_end = memory_pair()
        heard: list[tuple[str, int]] = []

        def broken(msg: Any) -> None:
            raise RuntimeError("a listener bug")

        async with FakeVehicle(vehicle_end, heartbeat_s=30.0), VehicleLink(ground) as link:
            remove = link.add_listener(lambda m: heard.append((m.get_type(), m.get_srcSystem())))
            link.add_listener(broken)  # logged, and neither the link nor the other listener notice
            await link.wait_vehicle(timeout_s=5)
            inject(ground, position, 1)
            inject(ground, position, 7)  # another system: not accepted, not heard
            await asyncio.sleep(0.05)
            assert ("HEARTBEAT", 1) in heard and ("GLOBAL_POSITION_INT", 1) in heard
            assert all(system == 1 for _, system in heard)
            assert link.telemetry.lat_deg == pytest.approx(47.397742)
            remove()
            remove()  # twice is harmless
            count = len(heard)
            inject(ground, position, 1)
            await asyncio.sleep(0.05)
            assert len(heard) == count

    asyncio.run(scenario())
