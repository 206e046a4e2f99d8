"""The vehicle's geofence as planner obstacles (``msf-gcs serve --gcs-fence obstacles``).

Before it plans a GCS's mission, the broker downloads the fence the vehicle holds (mission type FENCE: whoever
uploaded it, through the gateway or directly) and reads its zones as PX4 does (:mod:`sim.fence`: vertical prisms,
altitude ignored). Exclusion zones become obstacles of the scenario the legs are planned in:

- an exclusion circle is a cylinder of the same centre and radius over the whole height of the map (exact);
- an exclusion polygon is covered by one box per band of ``resolution_m`` across north: the band's part of the
  polygon (clipped exactly), as wide as that part reaches east. A cover, never less than the polygon; a concave
  polygon whose band holds two separate pieces is covered across the gap between them.

Inclusion zones are not turned into obstacles: the dense mission is checked against them instead
(:func:`outside_inclusion`), and refused when a leg leaves one, as the vehicle would breach it. A waypoint inside an
exclusion zone is refused by name before anything is planned (:func:`zone_of_waypoint`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from msf_gcs.gateway.legs import item_enu_m
from planners import Scenario
from planners.scenario import Box, Cylinder, Obstacle
from sim.fence import CIRCLE_EXCLUSION, CIRCLES, POLYGON_EXCLUSION, POLYGONS, Fence, FenceCircle, FencePolygon, Zone
from vehicle_link import MissionItem

__all__ = ["fence_of_items", "outside_inclusion", "with_exclusions", "zone_of_waypoint"]

Point2 = tuple[float, float]
_EPS_M = 1e-6


def fence_of_items(items: Sequence[MissionItem], scenario: Scenario) -> Fence:
    """The zones of a fence plan downloaded from the vehicle (positions in the scenario's ENU frame)."""
    zones: list[Zone] = []
    index = 0
    while index < len(items):
        item = items[index]
        if item.command in POLYGONS:
            count = max(round(item.param1), 1)
            vertices = [_en(m, scenario) for m in items[index : index + count]]
            if len(vertices) >= 3:
                inclusion = item.command != POLYGON_EXCLUSION
                zones.append(FencePolygon(inclusion=inclusion, vertices_en_m=tuple(vertices), first_seq=item.seq))
            index += count
            continue
        if item.command in CIRCLES and math.isfinite(item.param1) and item.param1 > 0:
            inclusion = item.command != CIRCLE_EXCLUSION
            zones.append(
                FenceCircle(inclusion=inclusion, center_en_m=_en(item, scenario), radius_m=item.param1, seq=item.seq)
            )
        index += 1
    return Fence(tuple(zones))


def with_exclusions(scenario: Scenario, fence: Fence) -> Scenario:
    """``scenario`` with every exclusion zone of ``fence`` added as obstacles (see the module docstring)."""
    extra: list[Obstacle] = []
    z_low, z_high = float(scenario.bounds.min_enu_m[2]), float(scenario.bounds.max_enu_m[2])
    for zone in fence.zones:
        if zone.inclusion:
            continue
        if isinstance(zone, FenceCircle):
            extra.append(Cylinder(center_en_m=zone.center_en_m, radius_m=zone.radius_m, z_min_m=z_low, z_max_m=z_high))
        else:
            extra.extend(_polygon_cover(zone.vertices_en_m, scenario.resolution_m, z_low, z_high))
    if not extra:
        return scenario
    return replace(scenario, obstacles=(*scenario.obstacles, *extra))


def zone_of_waypoint(item: MissionItem, scenario: Scenario, fence: Fence) -> str | None:
    """The label of the exclusion zone a positioned item lies in, or of the inclusion zone it lies outside."""
    point = item_enu_m(item, scenario.home)
    if point is None or (item.x_dege7 == 0 and item.y_dege7 == 0):
        return None
    broken = fence.violated(point)
    return broken[0].label if broken else None


def outside_inclusion(points_enu_m: np.ndarray, fence: Fence, step_m: float = 0.1) -> tuple[str, int] | None:
    """(zone label, index of the segment's end) for the first segment of a polyline that leaves an inclusion zone
    (sampled every ``step_m``), or None."""
    inclusions = [zone for zone in fence.zones if zone.inclusion]
    if not inclusions or len(points_enu_m) == 0:
        return None
    for index in range(len(points_enu_m)):
        a = points_enu_m[max(index - 1, 0)]
        b = points_enu_m[index]
        samples = max(math.ceil(float(np.linalg.norm(b[:2] - a[:2])) / step_m), 1)
        for t in np.linspace(0.0, 1.0, samples + 1):
            x, y = (a[:2] + t * (b[:2] - a[:2])).tolist()
            for zone in inclusions:
                if not zone.contains(x, y):
                    return zone.label, index
    return None


def _en(item: MissionItem, scenario: Scenario) -> Point2:
    point = item_enu_m(replace(item, frame=3), scenario.home)  # the altitude is ignored: any global frame will do
    assert point is not None
    return point[0], point[1]


def _polygon_cover(vertices: Sequence[Point2], band_m: float, z_low: float, z_high: float) -> list[Box]:
    ys = [v[1] for v in vertices]
    y_min, y_max = min(ys), max(ys)
    bands = max(math.ceil((y_max - y_min) / band_m), 1)
    boxes: list[Box] = []
    for k in range(bands):
        y0 = y_min + k * (y_max - y_min) / bands
        y1 = y_min + (k + 1) * (y_max - y_min) / bands
        # the open band: an edge lying on a band's border belongs to the band that holds area beside it
        piece = _clip_band(vertices, y0 + _EPS_M, y1 - _EPS_M)
        if len(piece) < 2:
            continue
        xs = [p[0] for p in piece]
        boxes.append(Box(min_enu_m=(min(xs) - _EPS_M, y0, z_low), max_enu_m=(max(xs) + _EPS_M, y1, z_high)))
    return boxes


def _clip_band(vertices: Sequence[Point2], y0: float, y1: float) -> list[Point2]:
    """Sutherland-Hodgman: the polygon clipped to y0 <= y <= y1."""
    points = list(vertices)
    for edge, above in ((y0, True), (y1, False)):
        clipped: list[Point2] = []
        for i, current in enumerate(points):
            previous = points[i - 1]
            inside_now = current[1] >= edge if above else current[1] <= edge
            inside_before = previous[1] >= edge if above else previous[1] <= edge
            if inside_now != inside_before:
                clipped.append(_cross(previous, current, edge))
            if inside_now:
                clipped.append(current)
        points = clipped
        if not points:
            break
    return points


def _cross(a: Point2, b: Point2, y: float) -> Point2:
    t = (y - a[1]) / (b[1] - a[1])
    return (a[0] + t * (b[0] - a[0]), y)
