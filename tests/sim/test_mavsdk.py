"""MAVSDK-Python 4.1 flies the simulator: discovery, health, home, take-off, Mission and MissionRaw uploads,
mission to completion, offboard, RTL and auto-disarm; the telemetry it sees never exceeds the scenario's limits.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass, field, replace
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionError, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync

from sim.frames import Frames
from sim.scenario import SimScenario

from .helpers import RunningSim, free_udp_port, scenario
from .helpers import connect_mavsdk as _connect
from .helpers import wait_for as _wait_for

SPEEDUP = 3.0  # MAVSDK streams offboard setpoints at 20 Hz wall: keep that well above 1 Hz sim


@dataclass
class Recorder:
    """Telemetry as MAVSDK reports it, for the limit checks."""

    velocities: list[tuple[float, float, float, bool]] = field(default_factory=list)  # n, e, d, level flight
    yaws: list[tuple[int, float]] = field(default_factory=list)  # timestamp_us, yaw_deg
    landed: Any = None

    async def run(self, tel: TelemetryAsync) -> None:
        async def landed() -> None:
            async for state in tel.subscribe_landed_state():
                self.landed = state

        async def velocity() -> None:
            async for pv in tel.subscribe_position_velocity_ned():
                v = pv.velocity
                self.velocities.append((v.north_m_s, v.east_m_s, v.down_m_s, self.landed == LandedState.IN_AIR))

        async def attitude() -> None:
            async for euler in tel.subscribe_attitude_euler():
                self.yaws.append((euler.timestamp_us, euler.yaw_deg))

        await asyncio.gather(landed(), velocity(), attitude())

    def check_limits(self, sc: SimScenario) -> None:
        limits = sc.limits
        assert len(self.velocities) > 100 and len(self.yaws) > 100
        speeds = [math.sqrt(n * n + e * e + d * d) for n, e, d, _ in self.velocities]
        assert max(speeds) <= limits.max_speed_mps * 1.02
        assert max(speeds) > 0.5  # it did fly
        level = [(n, e, d) for n, e, d, in_air in self.velocities if in_air and math.hypot(n, e) + abs(d) > 0.05]
        assert len(level) > 20
        pitches = [math.degrees(math.atan2(abs(d), math.hypot(n, e))) for n, e, d in level]
        assert max(pitches) <= limits.max_pitch_deg + 2.0
        rates = []
        for (t0, y0), (t1, y1) in zip(self.yaws, self.yaws[1:], strict=False):
            if t1 > t0:
                rates.append(abs((y1 - y0 + 180.0) % 360.0 - 180.0) / ((t1 - t0) * 1e-6))
        assert max(rates) <= limits.max_yaw_rate_dps * 1.05
        assert max(rates) > 1.0  # it did turn


def _mission_item(frames: Frames, x: float, y: float, z: float) -> MissionItem:
    lat, lon, _ = frames.enu_to_geodetic((x, y, 0.0))
    return MissionItem(
        latitude_deg=lat,
        longitude_deg=lon,
        relative_altitude_m=z,
        speed_m_s=2.0,
        is_fly_through=True,
        acceptance_radius_m=0.5,
    )


async def _flight(port: int, sc: SimScenario, frames: Frames, sim: Any) -> Recorder:
    mv, drone = await _connect(port)
    tel, act, mis, off = TelemetryAsync(drone), ActionAsync(drone), MissionAsync(drone), OffboardAsync(drone)
    recorder = Recorder()
    task = asyncio.ensure_future(recorder.run(tel))
    try:
        assert await _wait_for(tel.subscribe_health_all_ok(), bool)
        health = await tel.health()
        assert health.is_armable and health.is_global_position_ok and health.is_home_position_ok
        home = await _wait_for(tel.subscribe_home(), lambda h: True)
        lat, lon, alt = frames.home_geodetic()
        assert home.latitude_deg == pytest.approx(lat, abs=1e-7)
        assert home.longitude_deg == pytest.approx(lon, abs=1e-7)
        assert home.absolute_altitude_m == pytest.approx(alt, abs=0.01)

        await act.set_takeoff_altitude(3.0)
        assert await ParamAsync(drone).get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(3.0)
        await act.arm()
        await act.takeoff()
        await _wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.85)
        await _wait_for(tel.subscribe_landed_state(), lambda s: s == LandedState.IN_AIR)

        x0, y0, _ = sc.spawn_enu_m
        steep = [_mission_item(frames, x0, y0, 3.0), _mission_item(frames, x0 + 1.0, y0, 5.0)]
        with pytest.raises(MissionError) as refused:
            await mis.upload_mission(MissionPlan(steep))
        assert "UNSUPPORTED" not in str(refused.value.result)  # refused by validation, not for lack of support

        route = [
            (x0, y0, 3.0),
            (x0 + 1.5, y0, 3.5),
            (x0 + 3.0, y0 + 0.5, 4.0),
            (x0 + 4.5, y0 + 1.0, 4.0),
            (x0 + 6.0, y0 + 1.5, 4.0),
        ]
        await mis.upload_mission(MissionPlan([_mission_item(frames, *p) for p in route]))
        downloaded = await mis.download_mission()
        assert len(downloaded.mission_items) == 5
        for got, (x, y, z) in zip(downloaded.mission_items, route, strict=True):
            assert got.relative_altitude_m == pytest.approx(z, abs=1e-3)
            east, north, _ = frames.geodetic_to_enu(got.latitude_deg, got.longitude_deg, sc.home.alt_amsl_m)
            assert (east, north) == pytest.approx((x, y), abs=0.02)
        await mis.start_mission()
        progress = await _wait_for(mis.subscribe_mission_progress(), lambda p: p.current == p.total, timeout_s=60)
        assert progress.total == 5
        assert await mis.is_mission_finished()
        await _wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "HOLD")

        with pytest.raises(OffboardError):
            await off.start()  # no setpoint streamed yet: refused
        target = (16.0, 14.0, -8.0)  # NED: 17 m away, long enough to reach max_speed_mps
        await off.set_position_ned(PositionNedYaw(*target, 0.0))
        await off.start()
        await _wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "OFFBOARD")

        def near(pv: Any) -> bool:
            p = pv.position
            return math.dist((p.north_m, p.east_m, p.down_m), target) < 0.2

        await _wait_for(tel.subscribe_position_velocity_ned(), near, timeout_s=60)
        target = (16.0, 14.0, -11.0)  # then straight above: reached by the helical climb, within the pitch limit
        await off.set_position_ned(PositionNedYaw(*target, 0.0))
        await _wait_for(tel.subscribe_position_velocity_ned(), near, timeout_s=60)
        echo = sim.autopilot.setpoint
        assert echo is not None and echo.pos_ned_m == pytest.approx(target)
        await act.return_to_launch()
        await _wait_for(tel.subscribe_armed(), lambda armed: not armed, timeout_s=90)
        position = await tel.position_velocity_ned()
        assert math.hypot(position.position.north_m, position.position.east_m) < 0.3
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        mv.destroy()
    return recorder


@pytest.mark.timeout(150)
def test_mavsdk_flies_takeoff_mission_offboard_and_rtl() -> None:
    sc = replace(scenario("paper-map1"), boxes=(), cylinders=(), spheres=())  # open space: a long offboard leg
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], SPEEDUP) as sim:
        recorder = asyncio.run(_flight(port, sc, frames, sim))
        with sim.lock:
            events = [e["event"] for e in sim.history]
    recorder.check_limits(sc)
    assert "collision" not in events and "geofence_breach" not in events and "failsafe" not in events
    assert max(math.sqrt(n * n + e * e + d * d) for n, e, d, _ in recorder.velocities) > 0.95 * sc.limits.max_speed_mps


async def _raw_flight(port: int, frames: Frames, sc: SimScenario) -> None:
    mv, drone = await _connect(port)
    tel, act, raw = TelemetryAsync(drone), ActionAsync(drone), MissionRawAsync(drone)
    try:
        assert await _wait_for(tel.subscribe_health_all_ok(), bool)
        x0, y0, _ = sc.spawn_enu_m
        points = [(x0, y0, 3.0), (x0 + 1.0, y0, 3.0), (x0 + 2.0, y0 + 0.3, 3.2), (x0 + 3.0, y0 + 0.8, 3.2)]
        items = []
        for seq, (x, y, z) in enumerate(points):
            lat, lon, _ = frames.enu_to_geodetic((x, y, 0.0))
            command = 22 if seq == 0 else 16
            items.append(
                RawItem(
                    seq, 3, command, int(seq == 0), 1, 0.0, 0.4, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), z, 0
                )
            )
        lat, lon, _ = frames.enu_to_geodetic((*points[-1][:2], 0.0))
        items.append(
            RawItem(len(points), 3, 21, 0, 1, 0.0, 0.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), 0.0, 0)
        )
        await raw.upload_mission(items)
        back = await raw.download_mission()
        assert [(i.command, i.x, i.y) for i in back] == [(i.command, i.x, i.y) for i in items]
        await act.arm()
        await raw.start_mission()
        await _wait_for(tel.subscribe_in_air(), bool)
        await _wait_for(tel.subscribe_armed(), lambda armed: not armed, timeout_s=60)
        final = await raw.subscribe_mission_progress().__anext__()
        assert final.current == final.total == len(items)
    finally:
        mv.destroy()


@pytest.mark.timeout(120)
def test_mavsdk_mission_raw_takeoff_waypoints_land() -> None:
    sc = scenario("paper-map1")
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], SPEEDUP) as sim:
        asyncio.run(_raw_flight(port, frames, sc))
        ap = sim.autopilot
        assert not ap.state.armed and ap.state.landed
        enu = ap.pos_enu()
        assert enu[0] == pytest.approx(sc.spawn_enu_m[0] + 3.0, abs=0.5)
