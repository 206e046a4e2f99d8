"""Geofence plans (mission type FENCE) as PX4 reads them, as a pure model: items in, ``Fence`` out.

Follows PX4 ``src/modules/navigator/geofence.cpp`` and ``src/modules/mavlink/mavlink_mission.cpp``:

- MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002): one item per vertex, in order, each
  with ``param1`` = the polygon's vertex count; at least 3 vertices (fewer: MAV_MISSION_INVALID).
- MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004): centre in ``x``/``y``, ``param1`` = radius (m).
- MAV_CMD_NAV_FENCE_RETURN_POINT (5000): stored and downloaded, not used (as in PX4).
- Global frames only (0/3/5/6, and 10/11: the ground is flat); the altitude is ignored: every zone is a vertical
  prism. The scenario's bounds stay a fence of their own (``sim.safety``); this is the uploaded one.
- A point is allowed when it is inside every inclusion zone and outside every exclusion zone (PX4 ANDs all
  zones); an empty fence allows every point. Circles are open (``d < r`` is inside), as in PX4.

Zones live in local ENU metres about the scenario home (``x`` east, ``y`` north), the frame the planner and the
simulator share, so the planner or the gateway can read the same zones as obstacles. Point-in-polygon is the
crossing-number test (PNPOLY, W. R. Franklin); distances to a zone's boundary are exact; the self-intersection
check (PX4 supports simple polygons only) works on the integer degE7 vertices, so it is exact too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import common as mavlink

from sim.frames import Frames
from sim.mission_items import AMSL_FRAMES, RELATIVE_FRAMES, MissionItem

__all__ = [
    "CIRCLE_EXCLUSION",
    "CIRCLE_INCLUSION",
    "FENCE_RETURN_POINT",
    "POLYGON_EXCLUSION",
    "POLYGON_INCLUSION",
    "Fence",
    "FenceCircle",
    "FencePolygon",
    "Zone",
    "check_item",
    "check_plan",
    "check_position",
    "fence_from_items",
]

FloatArray = npt.NDArray[np.float64]

FENCE_RETURN_POINT = 5000
POLYGON_INCLUSION = 5001
POLYGON_EXCLUSION = 5002
CIRCLE_INCLUSION = 5003
CIRCLE_EXCLUSION = 5004
POLYGONS = frozenset({POLYGON_INCLUSION, POLYGON_EXCLUSION})
CIRCLES = frozenset({CIRCLE_INCLUSION, CIRCLE_EXCLUSION})
FENCE_COMMANDS = POLYGONS | CIRCLES | {FENCE_RETURN_POINT}
GLOBAL_FRAMES = RELATIVE_FRAMES | AMSL_FRAMES


@dataclass(frozen=True, kw_only=True)
class FencePolygon:
    """A polygon zone: vertices in ENU metres (east, north), in upload order; ``first_seq`` is its first item."""

    inclusion: bool
    vertices_en_m: tuple[tuple[float, float], ...]
    first_seq: int = 0
    _xy: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.vertices_en_m) < 3:
            raise ValueError(f"vertices_en_m: a polygon needs at least 3 vertices, got {len(self.vertices_en_m)}")
        object.__setattr__(self, "_xy", np.asarray(self.vertices_en_m, dtype=np.float64).reshape(-1, 2))

    @property
    def label(self) -> str:
        return f"{'inclusion' if self.inclusion else 'exclusion'} polygon at item {self.first_seq}"

    def contains(self, x_m: float, y_m: float) -> bool:
        """Crossing-number test: whether (x, y) lies inside the polygon."""
        xi, yi = self._xy[:, 0], self._xy[:, 1]
        xj, yj = np.roll(xi, 1), np.roll(yi, 1)
        straddles = (yi > y_m) != (yj > y_m)
        t = np.divide(y_m - yi, yj - yi, out=np.zeros_like(xi), where=straddles)
        crossings = straddles & (x_m < xi + t * (xj - xi))
        return bool(np.count_nonzero(crossings) % 2 == 1)

    def boundary_distance_m(self, x_m: float, y_m: float) -> float:
        """Exact horizontal distance from (x, y) to the polygon's edges."""
        a, b = self._xy, np.roll(self._xy, -1, axis=0)
        edge, rel = b - a, np.array([x_m, y_m]) - a
        length2 = np.einsum("ij,ij->i", edge, edge)
        along = np.divide(np.einsum("ij,ij->i", rel, edge), length2, out=np.zeros_like(length2), where=length2 > 0)
        t = np.clip(along, 0.0, 1.0)
        return float(np.min(np.hypot(*(rel - t[:, None] * edge).T)))


@dataclass(frozen=True, kw_only=True)
class FenceCircle:
    """A circular zone: centre in ENU metres (east, north), radius in metres; ``seq`` is its item."""

    inclusion: bool
    center_en_m: tuple[float, float]
    radius_m: float
    seq: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0.0):
            raise ValueError(f"radius_m: must be a finite number > 0, got {self.radius_m!r}")

    @property
    def label(self) -> str:
        return f"{'inclusion' if self.inclusion else 'exclusion'} circle at item {self.seq}"

    def contains(self, x_m: float, y_m: float) -> bool:
        return math.hypot(x_m - self.center_en_m[0], y_m - self.center_en_m[1]) < self.radius_m

    def boundary_distance_m(self, x_m: float, y_m: float) -> float:
        return abs(math.hypot(x_m - self.center_en_m[0], y_m - self.center_en_m[1]) - self.radius_m)


Zone = FencePolygon | FenceCircle


def _allows(zone: Zone, x_m: float, y_m: float) -> bool:
    return zone.contains(x_m, y_m) == zone.inclusion


@dataclass(frozen=True)
class Fence:
    """The zones of a geofence plan; ``allows`` is PX4's test (inside every inclusion, outside every exclusion)."""

    zones: tuple[Zone, ...] = ()

    @property
    def empty(self) -> bool:
        return not self.zones

    def allows(self, pos_enu_m: Sequence[float] | FloatArray) -> bool:
        """Whether a point (ENU metres; only x, y matter) satisfies every zone."""
        x, y = float(pos_enu_m[0]), float(pos_enu_m[1])
        return all(_allows(zone, x, y) for zone in self.zones)

    def violated(self, pos_enu_m: Sequence[float] | FloatArray) -> tuple[Zone, ...]:
        """The zones a point breaks (empty when allowed)."""
        x, y = float(pos_enu_m[0]), float(pos_enu_m[1])
        return tuple(zone for zone in self.zones if not _allows(zone, x, y))

    def boundary_distance_m(self, pos_enu_m: Sequence[float] | FloatArray) -> float:
        """Horizontal distance to the nearest zone boundary (``inf`` for an empty fence)."""
        x, y = float(pos_enu_m[0]), float(pos_enu_m[1])
        return min((zone.boundary_distance_m(x, y) for zone in self.zones), default=math.inf)

    def keep_allowing(self, pos_enu_m: Sequence[float] | FloatArray) -> tuple[Fence, tuple[Zone, ...]]:
        """Split into the zones that allow a point and those dropped because they do not (PX4 discards a zone
        that excludes home, or the vehicle's position when flying)."""
        dropped = self.violated(pos_enu_m)
        return Fence(tuple(zone for zone in self.zones if zone not in dropped)), dropped


# -- validation ------------------------------------------------------------------------------------------------


def check_position(item: MissionItem) -> tuple[int, str] | None:
    """Frame and coordinate checks shared by fence and rally items: ``None`` if fine, else (result, reason)."""
    if item.frame not in GLOBAL_FRAMES:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} not supported"
    if not -900_000_000 <= item.x_dege7 <= 900_000_000:
        return mavlink.MAV_MISSION_INVALID_PARAM5_X, f"item {item.seq}: latitude {item.x_dege7 * 1e-7:.7f} invalid"
    if not -1_800_000_000 <= item.y_dege7 <= 1_800_000_000:
        return mavlink.MAV_MISSION_INVALID_PARAM6_Y, f"item {item.seq}: longitude {item.y_dege7 * 1e-7:.7f} invalid"
    return None


def check_item(item: MissionItem) -> tuple[int, str] | None:
    """Per-item validation of a fence item: ``None`` if fine, else (MAV_MISSION_RESULT, reason)."""
    if item.command not in FENCE_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED, f"item {item.seq}: command {item.command} is not a fence item"
    problem = check_position(item)
    if problem is not None:
        return problem
    if item.command in POLYGONS:
        count = item.param1
        if not math.isfinite(count) or round(count) < 3:
            return mavlink.MAV_MISSION_INVALID, f"item {item.seq}: polygon of {count:g} vertices (at least 3)"
    if item.command in CIRCLES and not (math.isfinite(item.param1) and item.param1 > 0.0):
        return mavlink.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: circle radius {item.param1:g} m (must be > 0)"
    return None


def _orientation(p: tuple[int, int], q: tuple[int, int], r: tuple[int, int]) -> int:
    cross = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return (cross > 0) - (cross < 0)


def _on_segment(p: tuple[int, int], q: tuple[int, int], r: tuple[int, int]) -> bool:
    """Whether collinear point ``r`` lies on segment ``pq``."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def _segments_touch(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int], d: tuple[int, int]) -> bool:
    o1, o2, o3, o4 = _orientation(a, b, c), _orientation(a, b, d), _orientation(c, d, a), _orientation(c, d, b)
    if o1 != o2 and o3 != o4:
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def _polygon_problem(vertices: list[tuple[int, int]]) -> str | None:
    """Exact checks on integer degE7 vertices: distinct vertices, non-zero area, no crossing edges."""
    n = len(vertices)
    if len(set(vertices)) < n:
        return "repeated vertex"
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbouring edges share a vertex
            if _segments_touch(vertices[i], vertices[(i + 1) % n], vertices[j], vertices[(j + 1) % n]):
                return f"edges {i} and {j} cross"
    area2 = sum(vertices[i][0] * vertices[(i + 1) % n][1] - vertices[(i + 1) % n][0] * vertices[i][1] for i in range(n))
    return "zero area" if area2 == 0 else None


def check_plan(items: Sequence[MissionItem]) -> str | None:
    """Whole-plan check: every polygon is ``param1`` consecutive vertices of the same kind and a simple polygon.

    ``None`` if the plan is fine, else a one-line reason naming the item (answered with MAV_MISSION_INVALID).
    """
    index = 0
    while index < len(items):
        item = items[index]
        if item.command not in POLYGONS:
            index += 1
            continue
        count = round(item.param1)
        group = list(items[index : index + count])
        for member in group:
            if member.command != item.command or round(member.param1) != count:
                return f"item {member.seq}: breaks the {count}-vertex polygon starting at item {item.seq}"
        if len(group) < count:
            return f"item {item.seq}: polygon of {count} vertices has only {len(group)}"
        problem = _polygon_problem([(m.x_dege7, m.y_dege7) for m in group])
        if problem is not None:
            return f"item {item.seq}: polygon not simple ({problem})"
        index += count
    return None


def _en(item: MissionItem, frames: Frames) -> tuple[float, float]:
    x, y, _ = frames.geodetic_to_enu(item.x_dege7 * 1e-7, item.y_dege7 * 1e-7, frames.home.alt_amsl_m)
    return (x, y)


def fence_from_items(items: Sequence[MissionItem], frames: Frames) -> Fence:
    """The zones of a plan that passed ``check_item`` and ``check_plan`` (return points are skipped)."""
    zones: list[Zone] = []
    index = 0
    while index < len(items):
        item = items[index]
        if item.command in POLYGONS:
            count = round(item.param1)
            vertices = tuple(_en(m, frames) for m in items[index : index + count])
            zones.append(
                FencePolygon(inclusion=item.command == POLYGON_INCLUSION, vertices_en_m=vertices, first_seq=item.seq)
            )
            index += count
            continue
        if item.command in CIRCLES:
            inclusion, center = item.command == CIRCLE_INCLUSION, _en(item, frames)
            zones.append(FenceCircle(inclusion=inclusion, center_en_m=center, radius_m=item.param1, seq=item.seq))
        index += 1
    return Fence(tuple(zones))
