"""Reading and validating ``msf-plan/1`` plan files (written by ``msf-gcs plan``) as plain data.

Only the fields the ground link needs are turned into typed values: ``home``, the ``vehicle`` block, the flyable
``path_enu_m`` and the scenario's ``bounds`` (for a geofence). Every error is a :class:`PlanFileError`
(a ``ValueError``) whose one-line message names the field, e.g. ``path_enu_m[3][2]: must be a finite number``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vehicle_link.errors import PlanFileError

__all__ = ["PLAN_FORMAT", "Home", "Plan", "VehicleLimits", "load_plan", "plan_from_dict", "read_plan_document"]

PLAN_FORMAT = "msf-plan/1"

Point3 = tuple[float, float, float]

_VEHICLE_FIELDS = (
    "radius_m",
    "safety_margin_m",
    "cruise_speed_mps",
    "max_speed_mps",
    "min_speed_mps",
    "max_accel_mps2",
    "max_yaw_rate_dps",
    "max_turn_deg",
    "max_pitch_deg",
)


@dataclass(frozen=True, kw_only=True)
class Home:
    """The geodetic origin of the plan's ENU frame (WGS84); ``alt_amsl_m`` is ENU z = 0."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 <= self.lat_deg <= 90.0):
            raise PlanFileError(f"home.lat_deg: must be in [-90, 90], got {self.lat_deg}")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise PlanFileError(f"home.lon_deg: must be in [-180, 180], got {self.lon_deg}")
        if not (math.isfinite(self.alt_amsl_m) and -500.0 <= self.alt_amsl_m <= 10000.0):
            raise PlanFileError(f"home.alt_amsl_m: must be in [-500, 10000], got {self.alt_amsl_m}")


@dataclass(frozen=True, kw_only=True)
class VehicleLimits:
    """The scenario's vehicle block (metres, m/s, m/s², degrees, deg/s)."""

    radius_m: float
    safety_margin_m: float
    cruise_speed_mps: float
    max_speed_mps: float
    min_speed_mps: float
    max_accel_mps2: float
    max_yaw_rate_dps: float
    max_turn_deg: float
    max_pitch_deg: float

    def __post_init__(self) -> None:
        for name in _VEHICLE_FIELDS:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise PlanFileError(f"vehicle.{name}: must be a finite number >= 0, got {value}")
        if not 0.0 < self.cruise_speed_mps <= self.max_speed_mps:
            raise PlanFileError(
                f"vehicle.cruise_speed_mps: must be in (0, max_speed_mps={self.max_speed_mps}], "
                f"got {self.cruise_speed_mps}"
            )


@dataclass(frozen=True, kw_only=True)
class Plan:
    """What the ground link uses from a plan file; ``raw`` is the whole JSON object."""

    planner: str
    status: str
    home: Home
    vehicle: VehicleLimits
    path_enu_m: tuple[Point3, ...]
    bounds_min_enu_m: Point3
    bounds_max_enu_m: Point3
    scenario_name: str
    raw: dict[str, Any]
    violations: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.path_enu_m:
            raise PlanFileError(f"path_enu_m: empty (plan status {self.status!r}): nothing to fly")

    def unflyable_reason(self) -> str | None:
        """Why this plan should not be flown (status other than ``exact``, or limit violations), else None."""
        if self.status != "exact":
            return f"status: {self.status!r}, only 'exact' plans are flown"
        if self.violations:
            return f"violations: {len(self.violations)}, first: {self.violations[0]}"
        return None


def read_plan_document(path: str | Path) -> Any:
    """The JSON document of a plan file, not yet validated; :class:`PlanFileError` when it cannot be read or parsed."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise PlanFileError(f"{path}: cannot read: {error.strerror or error}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise PlanFileError(f"{path}: not JSON: {error.msg} at line {error.lineno}") from None


def load_plan(path: str | Path) -> Plan:
    """Read and validate a plan file; raises :class:`PlanFileError` with a one-line message."""
    return plan_from_dict(read_plan_document(path))


def plan_from_dict(data: Any) -> Plan:
    """Validate a decoded plan object; raises :class:`PlanFileError` naming the first bad field."""
    if not isinstance(data, dict):
        raise PlanFileError("plan: must be a JSON object")
    if data.get("format") != PLAN_FORMAT:
        raise PlanFileError(f"format: must be {PLAN_FORMAT!r}, got {data.get('format')!r}")
    scenario = _field(data, "scenario", dict)
    bounds = _field(scenario, "bounds", dict, "scenario.")
    home = _field(data, "home", dict)
    vehicle = _field(data, "vehicle", dict)
    return Plan(
        planner=str(_field(data, "planner", str)),
        status=str(_field(data, "status", str)),
        home=Home(**{name: _number(home, name, "home.") for name in ("lat_deg", "lon_deg", "alt_amsl_m")}),
        vehicle=VehicleLimits(**{name: _number(vehicle, name, "vehicle.") for name in _VEHICLE_FIELDS}),
        path_enu_m=_points(data.get("path_enu_m"), "path_enu_m"),
        bounds_min_enu_m=_point(bounds.get("min"), "scenario.bounds.min"),
        bounds_max_enu_m=_point(bounds.get("max"), "scenario.bounds.max"),
        scenario_name=str(scenario.get("name", "")),
        raw=data,
        violations=_strings(data.get("violations", []), "violations"),
    )


def _field(obj: dict[str, Any], name: str, kind: type, prefix: str = "") -> Any:
    if name not in obj:
        raise PlanFileError(f"{prefix}{name}: missing")
    value = obj[name]
    if not isinstance(value, kind):
        raise PlanFileError(f"{prefix}{name}: must be a JSON {'object' if kind is dict else 'string'}")
    return value


def _strings(value: Any, name: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise PlanFileError(f"{name}: must be a list of strings")
    return tuple(value)


def _number(obj: dict[str, Any], name: str, prefix: str) -> float:
    if name not in obj:
        raise PlanFileError(f"{prefix}{name}: missing")
    value = obj[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PlanFileError(f"{prefix}{name}: must be a finite number, got {value!r}")
    return float(value)


def _point(value: Any, name: str) -> Point3:
    if not isinstance(value, list) or len(value) != 3:
        raise PlanFileError(f"{name}: must be a list [x, y, z] of 3 numbers")
    coords = []
    for axis, coord in enumerate(value):
        if isinstance(coord, bool) or not isinstance(coord, int | float) or not math.isfinite(coord):
            raise PlanFileError(f"{name}[{axis}]: must be a finite number, got {coord!r}")
        coords.append(float(coord))
    return (coords[0], coords[1], coords[2])


def _points(value: Any, name: str) -> tuple[Point3, ...]:
    if value is None:
        raise PlanFileError(f"{name}: missing")
    if not isinstance(value, list):
        raise PlanFileError(f"{name}: must be a list of [x, y, z] points")
    return tuple(_point(point, f"{name}[{index}]") for index, point in enumerate(value))
