"""Mission exports: QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` (text), from mission items.

``.plan`` follows https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html (file version 1,
mission version 2, geoFence and rallyPoints version 2, which MAVSDK's importer requires): one ``SimpleItem`` per
mission item with the seven params (NaN written as ``null``, as QGroundControl does; lat/lon in degrees, printed
with enough digits that ``round(value * 1e7)`` gives back the item's degE7), plus an inclusion polygon fence from the
scenario's bounds (their horizontal rectangle; .plan fences carry no altitude).

WPL follows https://mavlink.io/en/file_formats/ : ``QGC WPL 110`` then one tab-separated line per item,
``INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE``, 10 decimals, autocontinue 1. There is no
home line: the items are the PX4 mission exactly (an ArduPilot vehicle takes line 0 as home).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from vehicle_link.mission_item import MissionItem
from vehicle_link.plan_file import Plan
from vehicle_link.plan_mission import MAV_FRAME_GLOBAL_RELATIVE_ALT, enu_to_geodetic

__all__ = ["fence_polygon_deg", "to_qgc_plan", "to_qgc_plan_text", "to_wpl_text"]

_MAV_AUTOPILOT_PX4 = 12
_MAV_TYPE_QUADROTOR = 2
_ALTITUDE_MODE_RELATIVE = 1
_GLOBAL_FRAMES = (0, 3, 5, 6, 10, 11)


def _param(value: float) -> float | None:
    return None if math.isnan(value) else value


def _coordinate(item: MissionItem, value_dege7: int) -> float:
    return value_dege7 / 1e7 if item.frame in _GLOBAL_FRAMES else float(value_dege7)


def fence_polygon_deg(plan: Plan) -> list[tuple[float, float]]:
    """The bounds' rectangle as (lat_deg, lon_deg) corners, counter-clockwise from (min x, min y)."""
    (x0, y0, _), (x1, y1, _) = plan.bounds_min_enu_m, plan.bounds_max_enu_m
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return [enu_to_geodetic(east, north, 0.0, plan.home)[:2] for east, north in corners]


def _simple_item(item: MissionItem) -> dict[str, Any]:
    params = [item.param1, item.param2, item.param3, item.param4]
    entry: dict[str, Any] = {
        "type": "SimpleItem",
        "autoContinue": bool(item.autocontinue),
        "command": item.command,
        "doJumpId": item.seq + 1,
        "frame": item.frame,
        "params": [_param(p) for p in params]
        + [_coordinate(item, item.x_dege7), _coordinate(item, item.y_dege7), item.z_m],
    }
    if item.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT:
        entry.update({"AMSLAltAboveTerrain": None, "Altitude": item.z_m, "AltitudeMode": _ALTITUDE_MODE_RELATIVE})
    return entry


def to_qgc_plan(plan: Plan, items: Sequence[MissionItem]) -> dict[str, Any]:
    """The QGroundControl .plan object for ``items`` (made from ``plan``), with the bounds as a fence."""
    home = plan.home
    return {
        "fileType": "Plan",
        "groundStation": "msf-gcs",
        "version": 1,
        "mission": {
            "version": 2,
            "firmwareType": _MAV_AUTOPILOT_PX4,
            "vehicleType": _MAV_TYPE_QUADROTOR,
            "cruiseSpeed": plan.vehicle.cruise_speed_mps,
            "hoverSpeed": plan.vehicle.cruise_speed_mps,
            "globalPlanAltitudeMode": _ALTITUDE_MODE_RELATIVE,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_amsl_m],
            "items": [_simple_item(item) for item in items],
        },
        "geoFence": {
            "version": 2,
            "circles": [],
            "polygons": [
                {"inclusion": True, "version": 1, "polygon": [[lat, lon] for lat, lon in fence_polygon_deg(plan)]}
            ],
        },
        "rallyPoints": {"version": 2, "points": []},
    }


def to_qgc_plan_text(plan: Plan, items: Sequence[MissionItem]) -> str:
    """:func:`to_qgc_plan` as indented JSON text (strict JSON: no NaN)."""
    return json.dumps(to_qgc_plan(plan, items), indent=2, allow_nan=False) + "\n"


def _wpl_number(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.10f}"


def to_wpl_text(items: Sequence[MissionItem]) -> str:
    """The ``QGC WPL 110`` text for ``items`` (item 0 marked current, autocontinue as in the items)."""
    lines = ["QGC WPL 110"]
    for index, item in enumerate(items):
        fields = [
            str(index),
            "1" if index == 0 else "0",
            str(item.frame),
            str(item.command),
            *(_wpl_number(p) for p in (item.param1, item.param2, item.param3, item.param4)),
            _wpl_number(_coordinate(item, item.x_dege7)),
            _wpl_number(_coordinate(item, item.y_dege7)),
            _wpl_number(item.z_m),
            str(item.autocontinue),
        ]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"
