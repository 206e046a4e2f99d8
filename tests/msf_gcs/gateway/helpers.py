"""Shared set-up for the gateway tests: the sparse mission on paper-map4, a gateway in-process, the simulator."""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d

from msf_gcs.gateway import BrokerOptions, Gateway, GatewaySettings
from msf_gcs.gateway.planning import flight_segments
from planners import Scenario, load_scenario
from planners.world import CollisionChecker, build_world
from sim import read_scenario
from tests.sim.helpers import RunningSim
from tests.vehicle_link.relay import LossyRelay
from vehicle_link import LinkConfig, MavutilTransport, MissionItem, VehicleLink

REPO = Path(__file__).resolve().parents[3]
MAP4 = REPO / "scenarios" / "paper-map4.json"
LAUNCH_ENU_M = (2.0, 2.0, 0.0)  # paper-map4's start: the simulator spawns below it

# Five waypoints on paper-map4 whose straight legs all pass within r_safe of an obstacle (checked in the tests),
# corners gentle enough for the vehicle's 90 deg turn limit once planned.
ROUTE_ENU_M = [(15.5, 3.5, 6.5), (25.5, 6.5, 8.5), (44.5, 15.5, 7.5), (48.5, 27.5, 13.5), (39.5, 42.5, 12.5)]
TAKEOFF_ALT_M = 5.5


def map4() -> Scenario:
    return load_scenario(MAP4)


def _dege7(scenario: Scenario, east_m: float, north_m: float) -> tuple[int, int]:
    home = scenario.home
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, home.lat_deg, home.lon_deg, home.alt_amsl_m)
    return round(float(lat) * 1e7), round(float(lon) * 1e7)


def waypoint(scenario: Scenario, seq: int, point: tuple[float, float, float], command: int = 16) -> MissionItem:
    x, y = _dege7(scenario, point[0], point[1])
    return MissionItem(seq=seq, frame=3, command=command, param2=0.5 if command == 16 else 0.0, param4=math.nan,
                       x_dege7=x, y_dege7=y, z_m=point[2])  # fmt: skip


def sparse_mission(
    scenario: Scenario, *, end: str = "land", route: list[tuple[float, float, float]] | None = None
) -> list[MissionItem]:
    """Take-off at the launch point, the route, then a landing below the last waypoint (or ``end="none"``)."""
    route = route or ROUTE_ENU_M
    items = [waypoint(scenario, 0, (LAUNCH_ENU_M[0], LAUNCH_ENU_M[1], TAKEOFF_ALT_M), command=22)]
    items += [waypoint(scenario, i + 1, p) for i, p in enumerate(route)]
    if end == "land":
        last = route[-1]
        items.append(waypoint(scenario, len(items), (last[0], last[1], 0.0), command=21))
    return items


@dataclass
class Setup:
    gateway: Gateway
    sim: Any
    direct_port: int
    missions: list[Any] = field(default_factory=list)

    def port(self, index: int) -> int:
        return self.gateway.gcs_endpoints[index].local_port


@asynccontextmanager
async def running(
    tmp_path: Path,
    *,
    gcs_urls: tuple[str, ...] = ("tcpin:127.0.0.1:0", "udpin:127.0.0.1:0"),
    broker: BrokerOptions | None = None,
    speedup: float = 5.0,
    lossy_seed: int | None = None,
    sim_log: Path | None = None,
) -> AsyncIterator[Setup]:
    """A gateway (planning on 2 threads) and the simulator (its own thread) on paper-map4, wired over loopback.

    The simulator has a second, direct link (``direct_port``) for reading its stored mission independently.
    ``lossy_seed``: the vehicle link goes through the lossy relay (30 % loss each way, duplicates, reordering)."""
    scenario = map4()
    missions: list[Any] = []
    with ThreadPoolExecutor(2) as executor:
        settings = GatewaySettings(
            vehicle_url="udpin:127.0.0.1:0", gcs_urls=gcs_urls, scenario=scenario,
            broker=broker or BrokerOptions(),
        )  # fmt: skip
        gateway = Gateway(settings, executor, on_mission=missions.append)
        await gateway.start()
        relay: LossyRelay | None = None
        try:
            vehicle_port = gateway.vehicle_endpoint.local_port
            if lossy_seed is not None:
                relay = LossyRelay(ground=("127.0.0.1", vehicle_port), loss=0.3, seed=lossy_seed)
                await relay.__aenter__()
                vehicle_port = relay.vehicle_port
            direct = _free_udp_port()
            sim_urls = [f"udpout:127.0.0.1:{vehicle_port}", f"udpin:127.0.0.1:{direct}"]
            with RunningSim(read_scenario(MAP4), sim_urls, speedup, log_path=sim_log) as sim:
                await gateway.link.wait_vehicle(timeout_s=20)
                yield Setup(gateway=gateway, sim=sim, direct_port=direct, missions=missions)
        finally:
            await gateway.stop()
            if relay is not None:
                await relay.__aexit__()


def _free_udp_port() -> int:
    from tests.sim.helpers import free_udp_port

    return free_udp_port()


async def stored_mission(direct_port: int, mission_type: int = 0) -> list[MissionItem]:
    """The simulator's plan of ``mission_type``, downloaded over its direct link (not through the gateway)."""
    transport = MavutilTransport(f"udpout:127.0.0.1:{direct_port}", system_id=247, component_id=190)
    async with VehicleLink(transport, LinkConfig(system_id=247, component_id=190)) as link:
        await link.wait_vehicle(timeout_s=10)
        return await link.download_mission(mission_type=mission_type)


def clearance_report(items: list[MissionItem], scenario: Scenario) -> float:
    """The smallest exact distance from any straight leg (and take-off/landing column) to an obstacle."""
    checker = CollisionChecker(build_world(scenario))
    chains, columns = flight_segments(items, scenario.home, LAUNCH_ENU_M)
    distances = [checker.path_clearance(np.array([p for _, p in chain]))[0] for chain in chains if len(chain) > 1]
    distances += [checker.path_clearance(np.array([bottom, top]))[0] for _, bottom, top in columns]
    return min(distances)
