"""Sparse -> dense, item checks and the exact verification of a dense mission, without sockets."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from msf_gcs.gateway.checks import ItemChecks
from msf_gcs.gateway.legs import build_dense, item_enu_m, legs_of, nearest_dege7
from msf_gcs.gateway.planning import clearance_rounder, flight_segments, plan_legs, verify_dense
from planners import Scenario, load_scenario
from planners.world import CollisionChecker, build_world
from tests.conftest import SCENARIOS
from tests.msf_gcs.gateway.helpers import LAUNCH_ENU_M, ROUTE_ENU_M, map4, sparse_mission, waypoint
from vehicle_link import MissionItem


def one_box() -> Scenario:
    """A 20 m map with one box x 8..10.003, y 0..20 (a wall), z 0..12."""
    data: dict[str, Any] = json.loads((SCENARIOS / "paper-map1.json").read_text())
    data["obstacles"] = [{"type": "box", "min": [8, 0, 0], "max": [10.003, 20, 12]}]
    return load_scenario(data)


def test_legs_start_above_the_launch_point_and_join_consecutive_waypoints() -> None:
    sc = map4()
    items = sparse_mission(sc)
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    assert [(leg.from_seq, leg.to_seq) for leg in legs] == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]  # lands below 5
    assert legs[0].start_enu_m == (2.0, 2.0, 5.5)
    assert all(math.dist(a.goal_enu_m, b.start_enu_m) < 1e-9 for a, b in itertools.pairwise(legs))
    elsewhere = replace(items[-1], x_dege7=items[-1].x_dege7 + 3000)  # land 33 m further north
    legs = legs_of([*items[:-1], elsewhere], sc.home, LAUNCH_ENU_M)
    assert legs[-1].to_seq == 6 and legs[-1].goal_enu_m[2] == legs[-1].start_enu_m[2]  # level, then down


def test_a_waypoint_on_the_ground_is_no_leg_end_and_rtl_is_a_leg_home() -> None:
    sc = map4()
    home_item = waypoint(sc, 0, (2.0, 2.0, 0.0))  # a WPL file's home line
    items = [home_item, *sparse_mission(sc, end="none")[:3]]
    items = [replace(item, seq=i) for i, item in enumerate(items)]
    items.append(MissionItem(seq=4, frame=2, command=20))
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    assert [(leg.from_seq, leg.to_seq) for leg in legs] == [(1, 2), (2, 3), (3, 4)]
    assert legs[-1].goal_enu_m[:2] == (2.0, 2.0)


def test_the_dense_mission_keeps_every_gcs_item_and_maps_both_ways() -> None:
    sc = map4()
    items = sparse_mission(sc)
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    paths = [np.array([leg.start_enu_m, np.add(leg.start_enu_m, leg.goal_enu_m) / 2, leg.goal_enu_m]) for leg in legs]
    dense = build_dense(items, legs, paths, sc.home, 0.2)
    assert len(dense.items) == len(items) + len(legs)  # one midpoint a leg
    for sparse, seq in enumerate(dense.dense_of_sparse):
        assert replace(dense.items[seq], seq=sparse).same_content(items[sparse])
        assert dense.reached(seq) == sparse
    assert [i.seq for i in dense.items] == list(range(len(dense.items)))
    assert dense.sparse_of_dense == tuple(sorted(dense.sparse_of_dense))
    midpoint = dense.items[1]
    assert (midpoint.command, midpoint.frame, midpoint.param2, midpoint.param1) == (16, 3, 0.2, 0.0)
    assert dense.reached(1) is None and dense.first_dense(1) == 1


def test_rtl_becomes_a_leg_home_and_a_landing() -> None:
    sc = map4()
    items = [*sparse_mission(sc, end="none")[:2], MissionItem(seq=2, frame=2, command=20)]
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    paths = [np.array([leg.start_enu_m, leg.goal_enu_m]) for leg in legs]
    dense = build_dense(items, legs, paths, sc.home, 0.2)
    assert [i.command for i in dense.items] == [22, 16, 16, 21]
    assert dense.reached(3) == 2 and dense.sparse_of_dense == (0, 1, 2, 2)
    assert item_enu_m(dense.items[3], sc.home) == pytest.approx((2.0, 2.0, 0.0), abs=0.01)


def test_a_path_along_a_wall_at_exactly_r_safe_stays_outside_it_once_stored() -> None:
    sc = one_box()
    checker = CollisionChecker(build_world(sc))
    x = 10.503  # r_safe = 0.5 from the wall's face; the nearest degE7 longitude is 1.6 mm west of it
    items = [waypoint(sc, 0, (12.0, 1.0, 6.0)), waypoint(sc, 1, (12.0, 17.0, 6.0))]
    ends = [item_enu_m(item, sc.home) for item in items]
    path = np.array([ends[0], *[(x, 2.0 + i * 0.37, 6.0) for i in range(40)], ends[1]])
    assert checker.path_clearance(path)[0] == pytest.approx(0.5)
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    nearest = build_dense(items, legs, [path], sc.home, 0.2)
    careful = build_dense(items, legs, [path], sc.home, 0.2, clearance_rounder(checker, sc.home))
    stored = [item_enu_m(i, sc.home) for i in nearest.items]
    assert max(p[0] for p in stored[1:-1]) < x  # rounding to the nearest degE7 crosses into r_safe
    assert verify_dense(careful, sc, checker, LAUNCH_ENU_M) is None
    chains, _ = flight_segments(careful.items, sc.home, LAUNCH_ENU_M)
    assert checker.path_clearance(np.array([p for _, p in chains[0]]))[0] >= 0.5


def test_verification_refuses_a_leg_through_an_obstacle_a_sharp_turn_and_a_blocked_take_off() -> None:
    sc = one_box()
    checker = CollisionChecker(build_world(sc))
    through = [waypoint(sc, 0, (2.0, 2.0, 5.0), command=22), waypoint(sc, 1, (15.0, 5.0, 6.0))]
    dense = build_dense(through, [], [], sc.home, 0.2)
    assert verify_dense(dense, sc, checker, (2.0, 2.0, 0.0)) == "msf: leg to wp 1 0.000 < 0.5 m"
    back = [through[0], waypoint(sc, 1, (5.0, 5.0, 6.0)), waypoint(sc, 2, (2.0, 2.5, 6.0))]
    dense = build_dense(back, [], [], sc.home, 0.2)
    assert verify_dense(dense, sc, checker, (2.0, 2.0, 0.0)) == "msf: turn at wp 1 166 deg > 90"
    dense = build_dense([replace(through[0], x_dege7=0, y_dege7=0)], [], [], sc.home, 0.2)
    assert verify_dense(dense, sc, checker, (9.0, 5.0, 0.0)) == "msf: take-off at wp 0 not clear"


def test_the_legs_of_the_test_route_all_cross_obstacles_and_plan_clear() -> None:
    sc = map4()
    checker = CollisionChecker(build_world(sc))
    route = [(2.0, 2.0, 5.5), *ROUTE_ENU_M]
    straight = [checker.path_clearance(np.array([a, b]))[0] for a, b in itertools.pairwise(route)]
    assert all(d < sc.vehicle.r_safe_m for d in straight)
    items = sparse_mission(sc)
    legs = legs_of(items, sc.home, LAUNCH_ENU_M)
    with ThreadPoolExecutor(2) as executor:
        plans = asyncio.run(plan_legs(sc, legs, executor, "msf-mtpo"))
    assert [p.status for p in plans] == ["exact"] * len(legs)
    dense = build_dense(items, legs, [p.path_enu_m for p in plans], sc.home, 0.2, clearance_rounder(checker, sc.home))
    assert verify_dense(dense, sc, checker, LAUNCH_ENU_M) is None


# -- item checks: the answer table ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def checks() -> ItemChecks:
    return ItemChecks(map4())


@pytest.mark.parametrize(
    ("change", "result", "text"),
    [
        ({"frame": 10}, 2, "msf: item 2: frame 10 unsupported"),
        ({"frame": 1}, 2, "msf: item 2: frame 1 unsupported"),
        ({"command": 112}, 3, "msf: item 2: cmd 112 unsupported"),
        ({"command": 17}, 3, "msf: item 2: cmd 17 unsupported"),
        ({"command": 177}, 3, "msf: item 2: cmd 177 unsupported"),
        ({"point": (63.0, 20.0, 5.0)}, 11, "msf: wp 2 outside map (east 63.0 > 50 m)"),
        ({"point": (20.0, -4.0, 5.0)}, 10, "msf: wp 2 outside map (north -4.0 < 0 m)"),
        ({"point": (20.0, 20.0, 25.0)}, 12, "msf: wp 2 outside map (alt 25.0 > 20 m)"),
        ({"point": (43.7, 25.5, 5.0)}, 10, "msf: wp 2 in obstacle (0.00 < 0.5 m)"),
        ({"point": (45.2, 26.0, 5.0)}, 10, "msf: wp 2 in obstacle (0.20 < 0.5 m)"),
    ],
)
def test_an_item_is_refused_with_the_table_result_and_text(
    checks: ItemChecks, change: dict[str, Any], result: int, text: str
) -> None:
    sc = checks.scenario
    item = waypoint(sc, 2, change.pop("point", ROUTE_ENU_M[0]))
    refusal = checks(replace(item, **change), 7)
    assert refusal is not None and (refusal.result, refusal.text) == (result, text)


def test_plannable_items_pass_the_checks(checks: ItemChecks) -> None:
    sc = checks.scenario
    for item in sparse_mission(sc):
        assert checks(item, 7) is None
    speed = MissionItem(seq=3, frame=2, command=178, param1=1, param2=3.0, param3=-1)
    assert checks(speed, 7) is None and checks(MissionItem(seq=4, frame=2, command=20), 7) is None
    x, y = nearest_dege7((20.0, 20.0, 0.0), sc.home)
    amsl = MissionItem(seq=1, frame=0, command=16, x_dege7=x, y_dege7=y, z_m=sc.home.alt_amsl_m + 15.5)
    assert checks(amsl, 7) is None
