"""From a plan's ENU path to MAVLink mission items and back (pure functions over plain data).

The contract the other tools rely on (issue 4):

* item 0 is NAV_TAKEOFF at the first point of ``path_enu_m``, to its altitude;
* optionally (default on) one DO_CHANGE_SPEED with ``cruise_speed_mps``;
* then one NAV_WAYPOINT per remaining point of ``path_enu_m``, in order;
* optionally a final NAV_LAND below the last point;
* frame 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT) for every item, lat/lon from the plan's ``home`` through pymap3d
  (``enu2geodetic``) rounded to degE7, altitude = the point's ENU z exactly (home.alt_amsl_m is ENU z 0).

Acceptance radius: ``vehicle.safety_margin_m`` by default (at least 0.1 m). The planned path keeps
``radius_m + safety_margin_m`` from every obstacle, so a vehicle whose centre passes within ``safety_margin_m`` of each
point still keeps its body clear of the obstacles near the point. Waypoints are fly-through: hold 0 s, pass radius
0 (through the point), yaw NaN (the autopilot's default heading). The DO_CHANGE_SPEED carries the takeoff point's
coordinates (frame 3, which every vehicle accepts; the position of a DO command is ignored).

The inverse (:func:`mission_to_enu`) is exact to the degE7 quantisation (about 1.1 cm north, less east).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import pymap3d

from vehicle_link.mission_item import MissionItem
from vehicle_link.plan_file import Home, Plan

__all__ = [
    "MAV_CMD_DO_CHANGE_SPEED",
    "MAV_CMD_NAV_LAND",
    "MAV_CMD_NAV_TAKEOFF",
    "MAV_CMD_NAV_WAYPOINT",
    "MAV_FRAME_GLOBAL_RELATIVE_ALT",
    "MissionOptions",
    "enu_to_geodetic",
    "geodetic_to_enu",
    "mission_to_enu",
    "plan_to_mission",
]

MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178
_NAV_COMMANDS = (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF)
_SPEED_TYPE_GROUND = 1.0


@dataclass(frozen=True, kw_only=True)
class MissionOptions:
    """How a plan becomes a mission. ``acceptance_radius_m`` None means ``max(safety_margin_m, 0.1)``."""

    acceptance_radius_m: float | None = None
    speed_item: bool = True
    land_at_end: bool = False

    def __post_init__(self) -> None:
        radius = self.acceptance_radius_m
        if radius is not None and not (math.isfinite(radius) and 0.0 < radius <= 100.0):
            raise ValueError(f"acceptance_radius_m must be in (0, 100] m, got {radius}")


def enu_to_geodetic(east_m: float, north_m: float, up_m: float, home: Home) -> tuple[float, float, float]:
    """ENU metres about ``home`` -> (lat_deg, lon_deg, alt_amsl_m), WGS84, via ``pymap3d.enu2geodetic``."""
    lat, lon, alt = pymap3d.enu2geodetic(east_m, north_m, up_m, home.lat_deg, home.lon_deg, home.alt_amsl_m)
    return float(lat), float(lon), float(alt)


def geodetic_to_enu(lat_deg: float, lon_deg: float, alt_amsl_m: float, home: Home) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_amsl_m) -> ENU metres about ``home``, via ``pymap3d.geodetic2enu``."""
    east, north, up = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_amsl_m, home.lat_deg, home.lon_deg, home.alt_amsl_m)
    return float(east), float(north), float(up)


def _point_item(
    seq: int, command: int, point: tuple[float, float, float], home: Home, params: tuple[float, float, float, float]
) -> MissionItem:
    lat, lon, _ = enu_to_geodetic(point[0], point[1], point[2], home)
    return MissionItem(
        seq=seq,
        frame=MAV_FRAME_GLOBAL_RELATIVE_ALT,
        command=command,
        param1=params[0],
        param2=params[1],
        param3=params[2],
        param4=params[3],
        x_dege7=round(lat * 1e7),
        y_dege7=round(lon * 1e7),
        z_m=point[2],
    )


def plan_to_mission(plan: Plan, options: MissionOptions | None = None) -> list[MissionItem]:
    """The mission items (seq 0..n-1) that fly ``plan.path_enu_m``; see the module docstring for the contract."""
    options = options or MissionOptions()
    path, home = plan.path_enu_m, plan.home
    radius_m = options.acceptance_radius_m or max(plan.vehicle.safety_margin_m, 0.1)
    items = [_point_item(0, MAV_CMD_NAV_TAKEOFF, path[0], home, (0.0, 0.0, 0.0, math.nan))]
    if options.speed_item:
        speed = plan.vehicle.cruise_speed_mps
        speed_params = (_SPEED_TYPE_GROUND, speed, -1.0, 0.0)
        items.append(_point_item(1, MAV_CMD_DO_CHANGE_SPEED, path[0], home, speed_params))
    for point in path[1:]:
        items.append(_point_item(len(items), MAV_CMD_NAV_WAYPOINT, point, home, (0.0, radius_m, 0.0, math.nan)))
    if options.land_at_end:
        last = path[-1]
        items.append(
            _point_item(len(items), MAV_CMD_NAV_LAND, (last[0], last[1], 0.0), home, (0.0, 0.0, 0.0, math.nan))
        )
    return items


def mission_to_enu(items: Sequence[MissionItem], home: Home) -> list[tuple[float, float, float]]:
    """ENU points (metres about ``home``) of the navigation items (takeoff, waypoints, land), in order.

    Items in frame 3 only; altitude is the relative altitude itself. Raises ValueError on other frames."""
    points = []
    for item in items:
        if item.command not in _NAV_COMMANDS:
            continue
        if item.frame != MAV_FRAME_GLOBAL_RELATIVE_ALT:
            raise ValueError(f"item {item.seq}: frame must be {MAV_FRAME_GLOBAL_RELATIVE_ALT}, got {item.frame}")
        east, north, _ = geodetic_to_enu(item.x_dege7 / 1e7, item.y_dege7 / 1e7, home.alt_amsl_m + item.z_m, home)
        points.append((east, north, item.z_m))
    return points
