"""From the sparse mission a GCS uploads to the dense mission the vehicle flies (pure functions, plain data).

A sparse mission is the operator's: take-off, a few waypoints drawn across the map, maybe DO_* items, a landing
or an RTL. Every straight leg between two consecutive airborne position items is replaced by the path
``planners.plan`` finds between them (``../shared/design/service.md`` 1.6, "Upload pipeline"):

* the GCS's own items are kept, field for field (seq renumbered): take-off, each waypoint at the end of its leg,
  landing, DO_* items before the leg that follows them (DO_JUMP is refused by the item check: a jump would fly
  an unplanned straight line from the jump to its target);
* each leg's inner path points become fly-through NAV_WAYPOINTs (frame 3, relative altitude = ENU z, hold 0,
  acceptance radius ``max(safety_margin_m, 0.1)``, pass radius 0, yaw NaN), as ``vehicle_link.plan_to_mission``;
* NAV_RETURN_TO_LAUNCH becomes a planned leg to above the launch point plus a NAV_LAND there;
* a position item on the ground (a WPL file's home item 0) and take-off/landing columns are vertical: no leg is
  planned into or out of a point on the ground, and a take-off/landing keeps its own horizontal position.

``DenseMission.sparse_of_dense`` maps each dense item to the sparse item the vehicle is working towards (for
MISSION_CURRENT) and ``reached`` maps the dense item that completes a sparse one to it (MISSION_ITEM_REACHED).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
import pymap3d

from planners import Home
from vehicle_link import MissionItem

__all__ = [
    "DO_JUMP",
    "NAV_LAND",
    "NAV_LOITER_TIME",
    "NAV_RTL",
    "NAV_TAKEOFF",
    "NAV_WAYPOINT",
    "DenseMission",
    "Leg",
    "build_dense",
    "item_enu_m",
    "legs_of",
    "nearest_dege7",
]

NAV_WAYPOINT = 16
NAV_LOITER_TIME = 19
NAV_RTL = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_JUMP = 177
LEG_GOALS = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME})
RELATIVE_FRAMES = frozenset({3, 6})
AMSL_FRAMES = frozenset({0, 5})
MISSION_FRAME = 2
GROUND_M = 0.05

Point = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class Leg:
    """One leg to plan: from the position of sparse item ``from_seq`` (-1: the launch point) to ``to_seq``."""

    from_seq: int
    to_seq: int
    start_enu_m: Point
    goal_enu_m: Point


@dataclass(frozen=True, kw_only=True)
class DenseMission:
    """The dense items and the maps between dense and sparse sequence numbers."""

    items: tuple[MissionItem, ...]
    sparse_of_dense: tuple[int, ...]
    dense_of_sparse: tuple[int, ...]
    sparse_count: int
    planned_enu_m: tuple[Point | None, ...]
    """For each dense item the planned point it was rounded from (None for the GCS's own items)."""

    @property
    def generated(self) -> tuple[bool, ...]:
        return tuple(point is not None for point in self.planned_enu_m)

    def first_dense(self, sparse_seq: int) -> int:
        """The first dense item of sparse item ``sparse_seq``'s leg (where MISSION_SET_CURRENT to it starts)."""
        return self.sparse_of_dense.index(sparse_seq)

    def reached(self, dense_seq: int) -> int | None:
        """The sparse item completed when dense item ``dense_seq`` is reached, if it completes one."""
        if not 0 <= dense_seq < len(self.sparse_of_dense):
            return None
        sparse = self.sparse_of_dense[dense_seq]
        return sparse if self.dense_of_sparse[sparse] == dense_seq else None


def item_enu_m(item: MissionItem, home: Home) -> Point | None:
    """ENU position (m about ``home``) of a position item in a relative or AMSL frame, else None.

    The altitude of a relative frame is ENU z (the scenario's home AMSL is the ENU z = 0 level)."""
    if item.frame not in RELATIVE_FRAMES | AMSL_FRAMES:
        return None
    lat, lon = item.x_dege7 * 1e-7, item.y_dege7 * 1e-7
    up = item.z_m if item.frame in RELATIVE_FRAMES else item.z_m - home.alt_amsl_m
    east, north, _ = pymap3d.geodetic2enu(lat, lon, home.alt_amsl_m, home.lat_deg, home.lon_deg, home.alt_amsl_m)
    return float(east), float(north), float(up)


def _has_position(item: MissionItem) -> bool:
    return not (item.x_dege7 == 0 and item.y_dege7 == 0)


def legs_of(items: Sequence[MissionItem], home: Home, launch_enu_m: Point) -> list[Leg]:
    """The legs to plan, in order. ``launch_enu_m`` is where the vehicle stands (take-off at its position).

    Take-off: the vehicle climbs vertically above where it stands (PX4 and the simulator), so the next leg starts
    there at the take-off altitude. RTL: a leg to above the launch point at the altitude reached."""
    legs: list[Leg] = []
    here: Point | None = None
    here_seq = -1
    launch = launch_enu_m
    for item in items:
        point = item_enu_m(item, home) if item.command != NAV_RTL else None
        if item.command == NAV_TAKEOFF:
            altitude = point[2] if point is not None else 2.5  # PX4's default take-off height when unknown
            here, here_seq = (launch[0], launch[1], altitude), item.seq
        elif item.command == NAV_LAND:
            if here is not None and point is not None and _has_position(item):
                above = (point[0], point[1], here[2])
                if math.dist(here, above) > 0.05:  # else it lands where it is
                    legs.append(Leg(from_seq=here_seq, to_seq=item.seq, start_enu_m=here, goal_enu_m=above))
            here = None
        elif item.command == NAV_RTL:
            if here is not None:
                legs.append(
                    Leg(
                        from_seq=here_seq, to_seq=item.seq, start_enu_m=here, goal_enu_m=(launch[0], launch[1], here[2])
                    )
                )
            here = None
        elif item.command in LEG_GOALS and point is not None:
            if point[2] <= GROUND_M:
                here = None  # a point on the ground (home): vertical, no leg into or out of it
                continue
            if here is not None and math.dist(here, point) > 1e-6:
                legs.append(Leg(from_seq=here_seq, to_seq=item.seq, start_enu_m=here, goal_enu_m=point))
            here, here_seq = point, item.seq
    return legs


Rounder = Callable[[Point], tuple[int, int]]


def nearest_dege7(point: Point, home: Home) -> tuple[int, int]:
    """Latitude and longitude of an ENU point in degE7, rounded to the nearest unit."""
    lat, lon, _ = pymap3d.enu2geodetic(point[0], point[1], 0.0, home.lat_deg, home.lon_deg, home.alt_amsl_m)
    return round(float(lat) * 1e7), round(float(lon) * 1e7)


def _waypoint(point: Point, radius_m: float, rounder: Rounder) -> MissionItem:
    x_dege7, y_dege7 = rounder(point)
    return MissionItem(
        seq=0,
        frame=3,
        command=NAV_WAYPOINT,
        param2=radius_m,
        param4=math.nan,
        x_dege7=x_dege7,
        y_dege7=y_dege7,
        z_m=float(point[2]),
    )


MIN_LEG_M = 0.02


def _distinct(path: npt.NDArray[np.float64]) -> list[npt.NDArray[np.float64]]:
    """The inner points of a path, dropping those within ``MIN_LEG_M`` of the point kept before them (or of the
    goal). A smoothed corner can leave chords of a millimetre; stored in degE7 (about 1 cm) their direction is
    noise, and a vehicle judging turns from it (as the simulator does) would see any angle. ``verify_dense``
    checks the thinned path exactly."""
    kept: list[npt.NDArray[np.float64]] = [path[0]]
    for point in path[1:-1]:
        if float(np.linalg.norm(point - kept[-1])) >= MIN_LEG_M:
            kept.append(point)
    inner = kept[1:]
    while inner and float(np.linalg.norm(path[-1] - inner[-1])) < MIN_LEG_M:
        inner.pop()
    return inner


def build_dense(
    items: Sequence[MissionItem],
    legs: Sequence[Leg],
    paths_enu_m: Sequence[npt.NDArray[np.float64]],
    home: Home,
    acceptance_radius_m: float,
    rounder: Rounder | None = None,
) -> DenseMission:
    """The dense mission: ``paths_enu_m[i]`` is the planned path of ``legs[i]`` (start to goal exactly).

    ``rounder`` turns a planned ENU point into degE7 latitude and longitude (default: the nearest unit)."""
    round_point: Rounder = rounder or (lambda point: nearest_dege7(point, home))
    by_goal = {leg.to_seq: (leg, path) for leg, path in zip(legs, paths_enu_m, strict=True)}
    dense: list[MissionItem] = []
    sparse_of_dense: list[int] = []
    dense_of_sparse: list[int] = []
    planned: list[Point | None] = []

    def emit(item: MissionItem, sparse: int, point: Point | None) -> None:
        dense.append(replace(item, seq=len(dense), current=0))
        sparse_of_dense.append(sparse)
        planned.append(point)

    for item in items:
        leg_plan = by_goal.get(item.seq)
        for inner in _distinct(leg_plan[1]) if leg_plan is not None else []:
            point = (float(inner[0]), float(inner[1]), float(inner[2]))
            emit(_waypoint(point, acceptance_radius_m, round_point), item.seq, point)
        if item.command == NAV_RTL and leg_plan is not None:
            goal = leg_plan[0].goal_enu_m
            emit(_waypoint(goal, acceptance_radius_m, round_point), item.seq, goal)
            land = _waypoint((goal[0], goal[1], 0.0), acceptance_radius_m, round_point)
            emit(replace(land, command=NAV_LAND, param2=0.0), item.seq, (goal[0], goal[1], 0.0))
        elif item.command == NAV_LAND and leg_plan is not None:
            goal = leg_plan[0].goal_enu_m
            emit(_waypoint(goal, acceptance_radius_m, round_point), item.seq, goal)
            emit(item, item.seq, None)
        else:
            emit(item, item.seq, None)
        dense_of_sparse.append(len(dense) - 1)
    return DenseMission(
        items=tuple(dense),
        sparse_of_dense=tuple(sparse_of_dense),
        dense_of_sparse=tuple(dense_of_sparse),
        sparse_count=len(items),
        planned_enu_m=tuple(planned),
    )
