"""MAVSDK-Python 4.1 with the simulator's fence, rally and orbit (issue 12), over loopback UDP.

One flight per test: upload and read back a geofence (an inclusion polygon and an exclusion circle) and a rally
point, then fly out of the fence three times under GF_ACTION warning, hold and return; the return lands at the
rally point, which is nearer than home. An orbit keeps its radius within 0.5 m once established and is reported
as PX4's orbit mode.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass, field, replace
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync, OrbitYawBehavior
from mavsdk.asyncio.plugins.geofence import Circle, FenceType, GeofenceAsync, GeofenceData, Point, Polygon
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from sim.frames import Frames
from sim.modes import Mode
from sim.scenario import SimScenario

from .helpers import RunningSim, free_udp_port, scenario, wait_for
from .helpers import connect_mavsdk as connect

SPEEDUP = 3.0  # MAVSDK streams offboard setpoints at 20 Hz wall: keep that well above 1 Hz sim
SQUARE_ENU = [(0.5, 0.5), (12.0, 0.5), (12.0, 12.0), (0.5, 12.0)]  # inclusion polygon, around home (2, 2)
HOLE_ENU, HOLE_RADIUS_M = (4.0, 8.0), 1.5  # exclusion circle, off every leg flown
RALLY_ENU = (10.0, 10.0, 0.0)


def _open(name: str = "paper-map1") -> SimScenario:
    return replace(scenario(name), boxes=(), cylinders=(), spheres=())


@dataclass
class Texts:
    """STATUSTEXT as MAVSDK reports it."""

    seen: list[str] = field(default_factory=list)

    async def run(self, tel: TelemetryAsync) -> None:
        async for status in tel.subscribe_status_text():
            self.seen.append(status.text)

    async def wait(self, fragment: str, timeout_s: float = 20.0) -> None:
        async def poll() -> None:
            while not any(fragment in text for text in self.seen):
                await asyncio.sleep(0.05)

        await asyncio.wait_for(poll(), timeout_s)


def _point(frames: Frames, x: float, y: float) -> Point:
    lat, lon, _ = frames.enu_to_geodetic((x, y, 0.0))
    return Point(lat, lon)


async def _fly_to(off: OffboardAsync, frames: Frames, x: float, y: float, z: float) -> None:
    """Offboard position target (ENU metres) and (re)start offboard."""
    n, e, d = frames.enu_to_ned((x, y, z))
    await off.set_position_ned(PositionNedYaw(n, e, d, 0.0))
    await off.start()


async def _fence_flight(port: int, sc: SimScenario, frames: Frames, sim: Any) -> None:
    mv, drone = await connect(port)
    tel, act, off = TelemetryAsync(drone), ActionAsync(drone), OffboardAsync(drone)
    fence, raw, param = GeofenceAsync(drone), MissionRawAsync(drone), ParamAsync(drone)
    texts = Texts()
    task = asyncio.ensure_future(texts.run(tel))
    try:
        assert await wait_for(tel.subscribe_health_all_ok(), bool)
        polygon = Polygon([_point(frames, x, y) for x, y in SQUARE_ENU], FenceType.INCLUSION)
        circle = Circle(_point(frames, *HOLE_ENU), HOLE_RADIUS_M, FenceType.EXCLUSION)
        await fence.upload_geofence(GeofenceData([polygon], [circle]))
        back = await fence.download_geofence()
        assert len(back.polygons) == 1 and len(back.circles) == 1
        assert back.polygons[0].fence_type == FenceType.INCLUSION and back.circles[0].fence_type == FenceType.EXCLUSION
        for got, want in zip(back.polygons[0].points, polygon.points, strict=True):
            assert got.latitude_deg == pytest.approx(want.latitude_deg, abs=1e-7)
            assert got.longitude_deg == pytest.approx(want.longitude_deg, abs=1e-7)
        assert back.circles[0].radius == pytest.approx(HOLE_RADIUS_M)

        lat, lon, _ = frames.enu_to_geodetic(RALLY_ENU)
        rally = RawItem(0, 6, 5100, 0, 1, 0.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), 0.0, 2)
        await raw.upload_rally_points([rally])
        assert [(i.command, i.x, i.y) for i in await raw.download_rallypoints()] == [(5100, rally.x, rally.y)]

        await param.set_param_float("MPC_XY_VEL_MAX", 2.0)  # short stopping distance past the fence
        await act.set_takeoff_altitude(3.0)
        await act.arm()
        await act.takeoff()
        await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.85)
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "HOLD")

        await param.set_param_int("GF_ACTION", 1)  # warning: the flight goes on
        await _fly_to(off, frames, 14.0, 4.0, 3.0)
        await texts.wait("Geofence breached: warning only")
        await wait_for(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.east_m > 11.8)  # x = 13.8
        assert (await tel.flight_mode()).name == "OFFBOARD"

        await param.set_param_int("GF_ACTION", 2)  # hold: stops just outside
        await _fly_to(off, frames, 8.0, 4.0, 3.0)
        await wait_for(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.east_m < 6.5, timeout_s=30)
        await _fly_to(off, frames, 14.0, 4.0, 3.0)
        await texts.wait("Geofence breached: holding")
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "HOLD")
        await off.stop()

        await param.set_param_int("GF_ACTION", 3)  # return: to the rally point, nearer than home
        await _fly_to(off, frames, 8.0, 4.0, 3.0)
        await wait_for(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.east_m < 6.5, timeout_s=30)
        await _fly_to(off, frames, 8.0, 14.0, 3.0)
        await texts.wait("Geofence breached: returning")
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "RETURN_TO_LAUNCH")
        await wait_for(tel.subscribe_armed(), lambda armed: not armed, timeout_s=60)
        landed = sim.autopilot.pos_enu()
        assert math.hypot(landed[0] - RALLY_ENU[0], landed[1] - RALLY_ENU[1]) < 0.3
    finally:
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
        mv.destroy()


@pytest.mark.timeout(120)
def test_mavsdk_geofence_breaches_warn_hold_and_return_to_the_nearest_rally_point() -> None:
    sc = _open()
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], SPEEDUP) as sim:
        asyncio.run(_fence_flight(port, sc, frames, sim))
        with sim.lock:
            breaches = [e for e in sim.history if e["event"] == "geofence_breach"]
            modes = [e["mode"] for e in sim.history if e["event"] == "mode"]
    assert [(b["fence"], b["action"]) for b in breaches] == [("plan", 1), ("plan", 2), ("plan", 3)]
    assert "RTL" in modes and modes[-1] == "RTL"


async def _orbit_flight(port: int, sc: SimScenario, frames: Frames, sim: Any) -> list[float]:
    mv, drone = await connect(port)
    tel, act = TelemetryAsync(drone), ActionAsync(drone)
    try:
        assert await wait_for(tel.subscribe_health_all_ok(), bool)
        await act.set_takeoff_altitude(4.0)
        await act.arm()
        await act.takeoff()
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "HOLD", timeout_s=30)
        lat, lon, _ = frames.enu_to_geodetic((10.0, 10.0, 0.0))
        await act.do_orbit(3.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon, sc.home.alt_amsl_m + 6.0)
        mode = await wait_for(tel.subscribe_flight_mode(), lambda m: m.name != "HOLD")
        assert sim.autopilot.mode == Mode.ORBIT
        center_n, center_e, _ = frames.enu_to_ned((10.0, 10.0, 0.0))

        def error(pv: Any) -> float:
            return math.hypot(pv.position.north_m - center_n, pv.position.east_m - center_e) - 3.0

        def established(pv: Any) -> bool:
            speed = math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s)
            return abs(error(pv)) < 0.3 and speed > 1.9 and abs(pv.position.down_m + 6.0) < 0.2

        await wait_for(tel.subscribe_position_velocity_ned(), established, timeout_s=60)
        errors = []
        async for pv in tel.subscribe_position_velocity_ned():
            errors.append(error(pv))
            if len(errors) >= 120:  # 5 Hz at 3x: 8 s of simulation time, most of a turn (9.4 s)
                break
        await act.hold()
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "HOLD")
        assert mode.name == "POSCTL"  # MAVSDK 4.1 has no orbit flight mode: it shows PX4's main mode
        return errors
    finally:
        mv.destroy()


@pytest.mark.timeout(120)
def test_mavsdk_orbit_keeps_its_radius_and_is_reported_as_orbit_mode() -> None:
    sc = _open()
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], SPEEDUP) as sim:
        errors = asyncio.run(_orbit_flight(port, sc, frames, sim))
    assert max(abs(e) for e in errors) < 0.5
