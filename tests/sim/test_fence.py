"""The fence model (``sim.fence``) and the rally choice (``sim.rally``), pure: geometry, validation, semantics."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from sim import fence as fn
from sim import rally
from sim.frames import Frames
from sim.mission_items import MissionItem

from .helpers import scenario

SC = scenario("paper-map1")
FRAMES = Frames(home=SC.home, spawn_enu_m=SC.spawn_enu_m)
L_SHAPE = ((0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (4.0, 4.0), (4.0, 10.0), (0.0, 10.0))  # concave


def _item(seq: int, command: int, x: float, y: float, param1: float, frame: int = 6) -> MissionItem:
    lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=0,
        autocontinue=1,
        param1=param1,
        param2=0.0,
        param3=0.0,
        param4=0.0,
        x_dege7=round(lat * 1e7),
        y_dege7=round(lon * 1e7),
        z_m=0.0,
    )


def _polygon(
    points: list[tuple[float, float]], command: int = fn.POLYGON_INCLUSION, first: int = 0
) -> list[MissionItem]:
    return [_item(first + k, command, x, y, len(points)) for k, (x, y) in enumerate(points)]


def test_concave_polygon_contains_and_boundary_distance() -> None:
    zone = fn.FencePolygon(inclusion=True, vertices_en_m=L_SHAPE)
    assert zone.contains(2.0, 8.0) and zone.contains(8.0, 2.0)
    assert not zone.contains(7.0, 7.0)  # the notch
    assert not zone.contains(-1.0, 5.0) and not zone.contains(5.0, 11.0)
    assert zone.boundary_distance_m(7.0, 7.0) == pytest.approx(3.0)  # to the inner corner edges (y = 4, x = 4)
    assert zone.boundary_distance_m(2.0, 2.0) == pytest.approx(2.0)
    assert zone.boundary_distance_m(13.0, 8.0) == pytest.approx(5.0)  # to the corner (10, 4)


def test_circle_is_open_and_fence_ands_all_zones() -> None:
    hole = fn.FenceCircle(inclusion=False, center_en_m=(2.0, 2.0), radius_m=1.0)
    assert hole.contains(2.5, 2.0) and not hole.contains(3.0, 2.0)  # on the circle is outside (PX4: d < r)
    fence = fn.Fence((fn.FencePolygon(inclusion=True, vertices_en_m=L_SHAPE), hole))
    assert fence.allows((8.0, 2.0, 5.0)) and not fence.allows((2.0, 2.0, 5.0)) and not fence.allows((7.0, 7.0, 0))
    assert [z.label for z in fence.violated((7.0, 7.0, 0.0))] == ["inclusion polygon at item 0"]
    kept, dropped = fence.keep_allowing((2.0, 2.5, 0.0))
    assert dropped == (hole,) and kept.zones == (fence.zones[0],)
    assert fn.Fence().allows((1e6, -1e6, 0.0)) and fn.Fence().boundary_distance_m((0, 0, 0)) == math.inf


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.0, 2 * math.pi, exclude_max=True), min_size=3, max_size=9, unique=True),
    st.floats(-12.0, 12.0),
    st.floats(-12.0, 12.0),
)
def test_convex_polygon_contains_agrees_with_half_planes(angles: list[float], x: float, y: float) -> None:
    """On a convex polygon, the crossing number agrees with 'left of every edge' (points near an edge skipped)."""
    vertices = [(10.0 * math.cos(a), 10.0 * math.sin(a)) for a in sorted(angles)]
    cross = [
        (bx - ax) * (y - ay) - (by - ay) * (x - ax)
        for (ax, ay), (bx, by) in zip(vertices, vertices[1:] + vertices[:1], strict=True)
    ]
    if min(abs(c) for c in cross) < 1e-6:
        return
    zone = fn.FencePolygon(inclusion=True, vertices_en_m=tuple(vertices))
    assert zone.contains(x, y) == all(c > 0 for c in cross)


def test_item_checks_name_the_problem() -> None:
    square = [(0.0, 0.0), (5.0, 0.0), (5.0, 5.0)]
    assert fn.check_item(_polygon(square)[0]) is None
    two = _item(0, fn.POLYGON_INCLUSION, 0.0, 0.0, 2.0)
    assert fn.check_item(two) == (mavlink.MAV_MISSION_INVALID, "item 0: polygon of 2 vertices (at least 3)")
    assert fn.check_item(_item(0, fn.CIRCLE_EXCLUSION, 1.0, 1.0, 0.0))[0] == mavlink.MAV_MISSION_INVALID_PARAM1
    assert fn.check_item(_item(0, 16, 1.0, 1.0, 0.0))[0] == mavlink.MAV_MISSION_UNSUPPORTED
    assert (
        fn.check_item(_item(0, fn.CIRCLE_INCLUSION, 1.0, 1.0, 3.0, frame=1))[0] == mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    )


def test_plan_checks_group_polygons_and_refuse_crossing_edges() -> None:
    square = [(1.0, 1.0), (9.0, 1.0), (9.0, 9.0), (1.0, 9.0)]
    mixed = [*_polygon(square), _item(4, fn.CIRCLE_EXCLUSION, 5.0, 5.0, 1.0), *_polygon(square[:3], first=5)]
    assert fn.check_plan(mixed) is None
    fence = fn.fence_from_items(mixed, FRAMES)
    assert [type(z).__name__ for z in fence.zones] == ["FencePolygon", "FenceCircle", "FencePolygon"]
    assert fence.zones[0].vertices_en_m[2] == pytest.approx((9.0, 9.0), abs=0.02)  # degE7: about 1 cm
    assert fn.check_plan(_polygon(square)[:3]) == "item 0: polygon of 4 vertices has only 3"
    broken = [*_polygon(square)[:2], _item(2, fn.POLYGON_EXCLUSION, 9.0, 9.0, 4.0), _polygon(square)[3]]
    assert fn.check_plan(broken) == "item 2: breaks the 4-vertex polygon starting at item 0"
    bow_tie = _polygon([(1.0, 1.0), (9.0, 9.0), (9.0, 1.0), (1.0, 9.0)])
    assert fn.check_plan(bow_tie) == "item 0: polygon not simple (edges 0 and 2 cross)"
    line = [
        dataclasses.replace(item, x_dege7=473977420 + 100 * k, y_dege7=85455940 + 100 * k)
        for k, item in enumerate(bow_tie[:3])
    ]
    assert (
        fn.check_plan([dataclasses.replace(item, param1=3.0) for item in line])
        == "item 0: polygon not simple (zero area)"
    )


def test_rally_point_checks_and_the_closest_destination() -> None:
    inside = _item(0, rally.RALLY_POINT, 10.0, 10.0, 0.0)
    assert rally.check_item(inside, SC, FRAMES) is None
    outside = _item(0, rally.RALLY_POINT, 30.0, 10.0, 0.0)
    assert rally.check_item(outside, SC, FRAMES)[0] == mavlink.MAV_MISSION_INVALID
    assert rally.check_item(_item(0, 16, 1.0, 1.0, 0.0), SC, FRAMES)[0] == mavlink.MAV_MISSION_UNSUPPORTED
    points = [(10.0, 10.0, 0.0), (18.0, 2.0, 0.0)]
    home = (2.0, 2.0, 0.0)
    assert rally.closest_destination((3.0, 3.0, 5.0), home, points) == -1
    assert rally.closest_destination((9.0, 12.0, 5.0), home, points) == 0
    assert rally.closest_destination((17.0, 5.0, 5.0), home, points) == 1
    assert rally.closest_destination((6.0, 6.0, 5.0), home, points) == -1  # a tie goes to home
