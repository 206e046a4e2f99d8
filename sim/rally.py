"""Rally points (mission type RALLY) and the choice of the return destination, as PX4 makes it.

MAV_CMD_NAV_RALLY_POINT (5100) items in a global frame (0/3/5/6, 10/11) carry a latitude, longitude and
altitude. Return mode of a multicopter (PX4 ``RTL_TYPE`` 0, the default; docs.px4.io, "Return Mode
(Multicopter)") flies to the closest safe landing point: a rally point or home, whichever is horizontally
nearer, and lands there. The simulator's ground is flat, so the vehicle lands on the ground below the point.
A rally point outside the scenario bounds could not be reached and is refused (MAV_MISSION_INVALID).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import common as mavlink

from sim.fence import check_position
from sim.frames import Frames
from sim.mission_items import MissionItem, item_enu_m
from sim.scenario import SimScenario

__all__ = [
    "RALLY_POINT",
    "check_item",
    "check_plan",
    "closest_destination",
    "rally_points_enu",
    "return_destination_ne_m",
]

RALLY_POINT = 5100
Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]


def check_item(item: MissionItem, scenario: SimScenario, frames: Frames) -> tuple[int, str] | None:
    """Per-item validation of a rally point: ``None`` if fine, else (MAV_MISSION_RESULT, reason)."""
    if item.command != RALLY_POINT:
        return mavlink.MAV_MISSION_UNSUPPORTED, f"item {item.seq}: command {item.command} is not a rally point"
    problem = check_position(item)
    if problem is not None:
        return problem
    if not math.isfinite(item.z_m):
        return mavlink.MAV_MISSION_INVALID_PARAM7, f"item {item.seq}: altitude not finite"
    x, y, _ = item_enu_m(item, frames)
    low, high = scenario.bounds_min_enu_m, scenario.bounds_max_enu_m
    if not (low[0] - 1e-3 <= x <= high[0] + 1e-3 and low[1] - 1e-3 <= y <= high[1] + 1e-3):
        return mavlink.MAV_MISSION_INVALID, f"item {item.seq}: rally point ({x:.1f}, {y:.1f}) m outside fence"
    return None


def check_plan(items: Sequence[MissionItem]) -> str | None:
    """Rally points are independent of each other: every plan of valid items is fine."""
    return None


def rally_points_enu(items: Sequence[MissionItem], frames: Frames) -> tuple[Vec3, ...]:
    """ENU positions of stored rally points (altitude per frame, as mission items)."""
    return tuple(item_enu_m(item, frames) for item in items)


def closest_destination(
    pos_enu_m: Sequence[float] | FloatArray, home_enu_m: Sequence[float], rally_enu_m: Sequence[Vec3]
) -> int:
    """Index of the rally point horizontally nearest to ``pos_enu_m`` if it is nearer than home, else -1 (home).

    Ties go to home.
    """

    def distance(point: Sequence[float]) -> float:
        return math.hypot(point[0] - pos_enu_m[0], point[1] - pos_enu_m[1])

    best, best_m = -1, distance(home_enu_m)
    for index, point in enumerate(rally_enu_m):
        if distance(point) < best_m:
            best, best_m = index, distance(point)
    return best


def return_destination_ne_m(
    pos_ned_m: FloatArray, frames: Frames, rally_enu_m: Sequence[Vec3]
) -> tuple[FloatArray, int]:
    """Where RTL lands, as NED (north, east) about the spawn point (home is the NED origin), and the rally
    point's index (-1: home)."""
    pos_enu = frames.ned_to_enu((float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2])))
    index = closest_destination(pos_enu, frames.ned_to_enu((0.0, 0.0, 0.0)), rally_enu_m)
    target = frames.enu_to_ned(rally_enu_m[index]) if index >= 0 else (0.0, 0.0, 0.0)
    return np.array(target[:2]), index
