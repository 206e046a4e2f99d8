"""Mission items as the vehicle stores them, per-item checks and the whole-mission geometric check.

Items are kept as received (command, frame, params, ``x``/``y`` in degE7, ``z`` in metres), so a download returns
exactly what was uploaded. Frames: 3/6 (relative altitude, which equals ENU z because home AMSL is the ENU z = 0
level), 0/5 (AMSL), 10/11 (terrain; the ground is flat at ENU z = 0 so it is treated as relative), and 2 (MISSION,
for non-position items). Geometric check (issue 3): a leg climbing steeper than ``max_pitch_deg`` or a turn sharper
than ``max_turn_deg`` at a waypoint is refused; take-off and the vertical legs into take-off and landing are exempt.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from sim.frames import Frames
from sim.scenario import SimScenario

__all__ = [
    "NAV_LAND",
    "NAV_TAKEOFF",
    "NAV_WAYPOINT",
    "MissionItem",
    "check_item",
    "check_mission",
    "item_enu_m",
    "quantisation_m",
]

NAV_WAYPOINT = 16
NAV_LOITER_TIME = 19
NAV_RTL = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178

POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF})
SUPPORTED_COMMANDS = POSITION_COMMANDS | {NAV_RTL, DO_CHANGE_SPEED}
RELATIVE_FRAMES = frozenset({3, 6, 10, 11})
AMSL_FRAMES = frozenset({0, 5})
MISSION_FRAME = 2

# MAV_MISSION_RESULT, from the dialect itself (common.xml numbering)
MISSION_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED  # 0
MISSION_ERROR = mavlink.MAV_MISSION_ERROR  # 1
MISSION_UNSUPPORTED_FRAME = mavlink.MAV_MISSION_UNSUPPORTED_FRAME  # 2
MISSION_UNSUPPORTED = mavlink.MAV_MISSION_UNSUPPORTED  # 3
MISSION_NO_SPACE = mavlink.MAV_MISSION_NO_SPACE  # 4
MISSION_INVALID = mavlink.MAV_MISSION_INVALID  # 5
MISSION_INVALID_PARAM5_X = mavlink.MAV_MISSION_INVALID_PARAM5_X  # 10
MISSION_INVALID_PARAM6_Y = mavlink.MAV_MISSION_INVALID_PARAM6_Y  # 11
MISSION_INVALID_PARAM7 = mavlink.MAV_MISSION_INVALID_PARAM7  # 12
MISSION_INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE  # 13
MISSION_DENIED = mavlink.MAV_MISSION_DENIED  # 14
MISSION_OPERATION_CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED  # 15


@dataclass(frozen=True, kw_only=True)
class MissionItem:
    """One stored item (MISSION_ITEM_INT fields; ``x_dege7``/``y_dege7`` latitude/longitude in degE7)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x_dege7: int
    y_dege7: int
    z_m: float

    @property
    def is_position(self) -> bool:
        return self.command in POSITION_COMMANDS


def item_enu_m(item: MissionItem, frames: Frames) -> tuple[float, float, float]:
    """ENU position of a position item (degE7 -> ENU with the scenario home, altitude per frame)."""
    lat, lon = item.x_dege7 * 1e-7, item.y_dege7 * 1e-7
    if item.frame in AMSL_FRAMES:
        return frames.relative_item_to_enu(lat, lon, item.z_m - frames.home.alt_amsl_m)
    return frames.relative_item_to_enu(lat, lon, item.z_m)


def _zero_position(item: MissionItem) -> bool:
    return item.x_dege7 == 0 and item.y_dege7 == 0


def check_item(item: MissionItem, scenario: SimScenario, frames: Frames) -> tuple[int, str] | None:
    """Per-item validation: ``None`` if fine, else (MAV_MISSION_RESULT, reason)."""
    if item.command not in SUPPORTED_COMMANDS:
        return MISSION_UNSUPPORTED, f"item {item.seq}: command {item.command} not supported"
    if not item.is_position:
        return None
    if item.frame not in RELATIVE_FRAMES | AMSL_FRAMES:
        return MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} not supported"
    if not math.isfinite(item.z_m):
        return MISSION_INVALID_PARAM7, f"item {item.seq}: altitude not finite"
    if item.command in (NAV_TAKEOFF, NAV_LAND) and _zero_position(item):
        z = item_enu_m(item, frames)[2]  # take-off / land at the current position: only the altitude matters
        floor, ceiling = scenario.bounds_min_enu_m[2], scenario.bounds_max_enu_m[2]
        if item.command == NAV_TAKEOFF and not floor - 1e-3 <= z <= ceiling + 1e-3:
            return MISSION_INVALID, f"item {item.seq}: z={z:.1f}m outside fence"
        return None
    if not (-900_000_000 <= item.x_dege7 <= 900_000_000):
        return MISSION_INVALID_PARAM5_X, f"item {item.seq}: latitude {item.x_dege7 * 1e-7:.7f} out of range"
    if not (-1_800_000_000 <= item.y_dege7 <= 1_800_000_000):
        return MISSION_INVALID_PARAM6_Y, f"item {item.seq}: longitude {item.y_dege7 * 1e-7:.7f} out of range"
    enu = item_enu_m(item, frames)
    low, high = scenario.bounds_min_enu_m, scenario.bounds_max_enu_m
    for axis, name in enumerate("xyz"):
        if item.command == NAV_LAND and axis == 2:
            continue  # a land item's altitude is ignored: it lands on the ground
        if not low[axis] - 1e-3 <= enu[axis] <= high[axis] + 1e-3:
            return MISSION_INVALID, f"item {item.seq}: {name}={enu[axis]:.1f}m outside fence"
    return None


def _points(items: Sequence[MissionItem], frames: Frames) -> list[tuple[int, int, np.ndarray | None]]:
    """Position items as (seq, command, ENU point or ``None`` for "at the current position")."""
    points: list[tuple[int, int, np.ndarray | None]] = []
    for item in items:
        if not item.is_position:
            continue
        at_current = item.command in (NAV_TAKEOFF, NAV_LAND) and _zero_position(item)
        points.append((item.seq, item.command, None if at_current else np.asarray(item_enu_m(item, frames))))
    return points


def quantisation_m(frames: Frames) -> float:
    """Largest horizontal error of a leg from rounding both end points to degE7 (half a unit each, both axes)."""
    unit_m = 1e-7 * math.pi / 180.0 * 6_378_137.0
    return 2.0 * 0.5 * unit_m * math.hypot(1.0, math.cos(math.radians(frames.home.lat_deg)))


def _turn_deg(leg_in: np.ndarray, leg_out: np.ndarray, slack_m: float) -> float:
    """Turning angle between two legs, less what degE7 rounding of ``slack_m`` could have added to it."""
    len_in, len_out = float(np.linalg.norm(leg_in)), float(np.linalg.norm(leg_out))
    cos_turn = min(max(float(np.dot(leg_in, leg_out)) / (len_in * len_out), -1.0), 1.0)
    error = math.asin(min(1.0, slack_m / len_in)) + math.asin(min(1.0, slack_m / len_out))
    return math.degrees(max(math.acos(cos_turn) - min(error, math.radians(2.0)), 0.0))  # at most 2 deg of doubt


def check_mission(
    items: Sequence[MissionItem], frames: Frames, max_pitch_deg: float, max_turn_deg: float
) -> str | None:
    """The geometric check; ``None`` if the mission is flyable, else a one-line reason naming item and angle.

    Legs into a take-off or land item are vertical and exempt, as are legs to or from a point on the ground (a
    QGC WPL file's item 0 is often home, at ground level); so are turns next to them. Repeated points
    (zero-length legs) are skipped, so the turn across them is still checked. Angles are judged with the benefit
    of the doubt of the degE7 rounding (about 1.5 cm per leg), so that a path planned exactly at a limit in ENU
    is not refused for the rounding of its coordinates; the angle reported is the one of the rounded points.
    """
    slack_m = quantisation_m(frames)
    floor_m = frames.spawn_enu_m[2] + 0.05  # a point on the ground: legs to or from it are take-off / landing
    anchor: np.ndarray | None = None
    anchor_seq = -1
    previous_leg: np.ndarray | None = None
    for seq, command, point in _points(items, frames):
        on_ground = point is not None and point[2] <= floor_m
        if command in (NAV_TAKEOFF, NAV_LAND) or point is None or anchor is None or on_ground or anchor[2] <= floor_m:
            anchor, anchor_seq = (None if command == NAV_LAND else point), seq
            previous_leg = None
            continue
        leg = point - anchor
        horizontal = math.hypot(leg[0], leg[1])
        if float(np.linalg.norm(leg)) < 1e-3:
            continue
        if math.degrees(math.atan2(abs(leg[2]), horizontal + slack_m)) > max_pitch_deg + 1e-6:
            pitch = math.degrees(math.atan2(abs(leg[2]), horizontal))
            return f"item {seq}: climb {pitch:.1f}deg > max {max_pitch_deg:g}"
        if previous_leg is not None and _turn_deg(previous_leg, leg, slack_m) > max_turn_deg + 1e-6:
            turn = _turn_deg(previous_leg, leg, 0.0)
            return f"item {anchor_seq}: turn {turn:.1f}deg > max {max_turn_deg:g}"
        anchor, anchor_seq, previous_leg = point, seq, leg
    return None
