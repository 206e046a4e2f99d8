"""``--gcs-fence obstacles``: the vehicle's exclusion zones become planner obstacles for the missions a GCS uploads."""

from __future__ import annotations

import asyncio
import itertools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from msf_gcs.gateway import BrokerOptions
from msf_gcs.gateway.fence_zones import fence_of_items, outside_inclusion, with_exclusions
from msf_gcs.gateway.planning import flight_segments
from planners import plan
from planners.scenario import Box, Cylinder
from sim.fence import Fence, FenceCircle, FencePolygon
from tests.msf_gcs.gateway.helpers import (
    LAUNCH_ENU_M,
    ROUTE_ENU_M,
    map4,
    running,
    sparse_mission,
    stored_mission,
    waypoint,
)
from tests.msf_gcs.gateway.qgc import QgcClient
from vehicle_link import MissionItem

R_SAFE_M = 0.5
# on the planned leg wp1 -> wp2 of the route, in free space (2.5 m from the nearest obstacle at 7.5 m altitude)
CENTER_EN_M, RADIUS_M = (21.2, 5.5), 0.8


def fence_item(seq: int, command: int, east_north: tuple[float, float], param1: float) -> MissionItem:
    item = waypoint(map4(), seq, (east_north[0], east_north[1], 0.0))
    return replace(item, command=command, param1=param1, param2=0.0, param4=0.0, mission_type=1)


def test_a_concave_polygon_is_covered_by_its_boxes_and_a_circle_is_a_full_height_cylinder() -> None:
    scenario = replace(map4(), obstacles=())
    l_shape = ((10.0, 10.0), (20.0, 10.0), (20.0, 13.0), (13.0, 13.0), (13.0, 20.0), (10.0, 20.0))
    fence = Fence((FencePolygon(inclusion=False, vertices_en_m=l_shape), FenceCircle(
        inclusion=False, center_en_m=(30.0, 30.0), radius_m=2.0)))  # fmt: skip
    obstacles = with_exclusions(scenario, fence).obstacles
    boxes = [o for o in obstacles if isinstance(o, Box)]
    [cylinder] = [o for o in obstacles if isinstance(o, Cylinder)]
    assert cylinder.center_en_m == (30.0, 30.0) and cylinder.radius_m == 2.0
    assert (cylinder.z_min_m, cylinder.z_max_m) == (scenario.bounds.min_enu_m[2], scenario.bounds.max_enu_m[2])
    polygon = fence.zones[0]
    rng = np.random.default_rng(7)
    inside = [p for p in rng.uniform(9.0, 21.0, size=(4000, 2)) if polygon.contains(*p)]
    assert len(inside) > 1000
    for x, y in inside:
        assert any(b.min_enu_m[0] <= x <= b.max_enu_m[0] and b.min_enu_m[1] <= y <= b.max_enu_m[1] for b in boxes)
    area = sum((b.max_enu_m[0] - b.min_enu_m[0]) * (b.max_enu_m[1] - b.min_enu_m[1]) for b in boxes)
    assert 51.0 <= area <= 51.0 + 1.0  # the L's 51 m2, covered by 1 m bands: the cover is exact here (edges on bands)


def test_inclusion_zones_are_checked_not_planned_and_fence_items_parse_as_px4_reads_them() -> None:
    scenario = map4()
    square = [(5.0, 5.0), (45.0, 5.0), (45.0, 45.0), (5.0, 45.0)]
    items = [fence_item(i, 5001, p, 4) for i, p in enumerate(square)]
    items.append(fence_item(4, 5004, CENTER_EN_M, RADIUS_M))
    fence = fence_of_items(items, scenario)
    assert [z.inclusion for z in fence.zones] == [True, False]
    assert all(math.dist(a, b) < 0.02 for a, b in zip(fence.zones[0].vertices_en_m, square, strict=True))
    assert len(with_exclusions(scenario, fence).obstacles) == len(scenario.obstacles) + 1
    path = np.array([[10.0, 10.0, 5.0], [20.0, 10.0, 5.0], [48.0, 10.0, 5.0]])
    assert outside_inclusion(path, fence) == ("inclusion polygon at item 0", 2)
    assert outside_inclusion(path[:2], fence) is None


def horizontal_clearance(items: list[MissionItem]) -> float:
    """The smallest horizontal distance from the dense mission's legs (as stored) to the circle's centre."""
    chains, _ = flight_segments(items, map4().home, LAUNCH_ENU_M)
    centre, best = np.array(CENTER_EN_M), math.inf
    for chain in chains:
        for (_, a), (_, b) in itertools.pairwise(chain):
            a2, b2 = np.array(a[:2]), np.array(b[:2])
            edge = b2 - a2
            t = 0.0 if not edge.any() else float(np.clip((centre - a2) @ edge / (edge @ edge), 0.0, 1.0))
            best = min(best, float(np.linalg.norm(a2 + t * edge - centre)))
    return best


@pytest.mark.timeout(120)
def test_a_mission_is_planned_around_the_exclusion_circle_the_gcs_uploaded_and_a_waypoint_in_it_is_refused(
    tmp_path: Path,
) -> None:
    scenario = map4()
    unfenced = plan(replace(scenario, start_enu_m=ROUTE_ENU_M[0], goal_enu_m=ROUTE_ENU_M[1])).path_enu_m
    samples = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(unfenced)])
    assert min(np.linalg.norm(samples[:, :2] - CENTER_EN_M, axis=1)) < RADIUS_M  # the circle is in the way
    circle = [fence_item(0, 5004, CENTER_EN_M, RADIUS_M)]
    inside = list(ROUTE_ENU_M)
    inside[1] = (CENTER_EN_M[0], CENTER_EN_M[1], 7.5)

    async def main() -> None:
        async with running(tmp_path, broker=BrokerOptions(fence="obstacles")) as setup:
            client = QgcClient(f"tcp:127.0.0.1:{setup.port(0)}")
            try:
                await asyncio.to_thread(client.wait_heartbeat)
                fenced = await asyncio.to_thread(client.upload, circle, 1)
                accepted = await asyncio.to_thread(client.upload, sparse_mission(scenario))
                refused = await asyncio.to_thread(client.upload, sparse_mission(scenario, route=inside))
            finally:
                client.close()
            assert fenced.ack_type == 0, fenced  # the fence itself passes through to the vehicle
            assert accepted.ack_type == 0, accepted
            stored = await stored_mission(setup.direct_port)
            assert horizontal_clearance(stored) >= RADIUS_M + R_SAFE_M - 1e-3
            assert refused.ack_type == 5 and "msf: wp 2 breaks exclusion circle at item 0" in (refused.statustext), (
                refused
            )
            assert all(a.same_content(b) for a, b in zip(await stored_mission(setup.direct_port), stored, strict=True))

    asyncio.run(main())


def test_the_fence_option_is_checked_and_reaches_the_broker_from_the_settings() -> None:
    from concurrent.futures import ThreadPoolExecutor

    from msf_gcs.api.gateway_hooks import BrokeredMissions, build_gateway
    from msf_gcs.settings import Settings
    from tests.msf_gcs.gateway.helpers import MAP4

    with pytest.raises(ValueError, match="fence must be 'pass' or 'obstacles'"):
        BrokerOptions(fence="exclusions")
    assert Settings().gcs_fence == "pass"
    settings = Settings(gcs=("tcpin:127.0.0.1:0",), vehicles=("udpin:127.0.0.1:0",), scenario=str(MAP4),
                        gcs_fence="obstacles")  # fmt: skip
    with ThreadPoolExecutor(1) as executor:
        gateway = build_gateway(settings, executor, BrokeredMissions())
    assert gateway.settings.broker.fence == "obstacles"
