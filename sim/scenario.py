"""The simulator's own, lean reader of the ``msf-scenario/1`` format (see ``scenarios/README.md``).

Deliberately independent of ``planners.scenario``: the simulator is the ground truth for safety, so it must not
share a parsing bug with the planner it checks. Every error is a ``ValueError`` whose message starts with the
JSON path of the offending field (``vehicle.max_speed_mps: must be > 0, got -1``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "SimBox",
    "SimCylinder",
    "SimDynamic",
    "SimHome",
    "SimLimits",
    "SimScenario",
    "SimSphere",
    "read_scenario",
]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class SimHome:
    """Geodetic origin of the ENU frame; ``alt_amsl_m`` is the ground level ENU z = 0."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True, kw_only=True)
class SimLimits:
    """The scenario's ``vehicle`` block (sizes in m, speeds in m/s, angles in degrees)."""

    radius_m: float = 0.3
    safety_margin_m: float = 0.2
    cruise_speed_mps: float = 2.0
    max_speed_mps: float = 5.0
    min_speed_mps: float = 0.0
    max_accel_mps2: float = 3.0
    max_yaw_rate_dps: float = 90.0
    max_turn_deg: float = 90.0
    max_pitch_deg: float = 45.0

    def __post_init__(self) -> None:
        for name in ("cruise_speed_mps", "max_speed_mps", "max_accel_mps2", "max_yaw_rate_dps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"vehicle.{name}: must be > 0, got {getattr(self, name):g}")
        for name in ("radius_m", "safety_margin_m", "min_speed_mps"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"vehicle.{name}: must be >= 0, got {getattr(self, name):g}")
        for name, high in (("max_turn_deg", 180.0), ("max_pitch_deg", 90.0)):
            if not 0.0 < getattr(self, name) <= high:
                raise ValueError(f"vehicle.{name}: must be in (0, {high:g}] degrees, got {getattr(self, name):g}")
        if not self.min_speed_mps <= self.cruise_speed_mps <= self.max_speed_mps:
            raise ValueError(
                f"vehicle.cruise_speed_mps: must be within [min_speed_mps, max_speed_mps] = "
                f"[{self.min_speed_mps:g}, {self.max_speed_mps:g}], got {self.cruise_speed_mps:g}"
            )

    @property
    def r_safe_m(self) -> float:
        """Clearance the path keeps from every obstacle surface."""
        return self.radius_m + self.safety_margin_m


@dataclass(frozen=True, kw_only=True)
class SimBox:
    """Axis-aligned box, ENU metres."""

    min_enu_m: Vec3
    max_enu_m: Vec3
    index: int = 0  # position in the scenario's ``obstacles`` list


@dataclass(frozen=True, kw_only=True)
class SimCylinder:
    """Vertical cylinder about ``center_en_m`` from ``z_min_m`` to ``z_max_m``."""

    center_en_m: tuple[float, float]
    radius_m: float
    z_min_m: float
    z_max_m: float
    index: int = 0


@dataclass(frozen=True, kw_only=True)
class SimSphere:
    """Sphere about ``center_enu_m``."""

    center_enu_m: Vec3
    radius_m: float
    index: int = 0


@dataclass(frozen=True, kw_only=True)
class SimDynamic:
    """A sphere of ``radius_m`` moving on a horizontal circle (see ``sim.world.dynamic_position_enu_m``)."""

    id: str
    radius_m: float
    center_enu_m: Vec3
    circle_radius_m: float
    speed_low_mps: float
    speed_high_mps: float
    seed: int


@dataclass(frozen=True, kw_only=True)
class SimScenario:
    """What the simulator needs from a scenario."""

    name: str
    bounds_min_enu_m: Vec3
    bounds_max_enu_m: Vec3
    start_enu_m: Vec3
    home: SimHome
    limits: SimLimits
    boxes: tuple[SimBox, ...]
    cylinders: tuple[SimCylinder, ...]
    spheres: tuple[SimSphere, ...]
    dynamic: tuple[SimDynamic, ...]

    @property
    def spawn_enu_m(self) -> Vec3:
        """Where the vehicle spawns landed: the start's x, y on the floor of the bounds."""
        return (self.start_enu_m[0], self.start_enu_m[1], self.bounds_min_enu_m[2])


def _obj(value: object, path: str, required: set[str], optional: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{path}: must be an object, got {type(value).__name__}")
    unknown = sorted(set(value) - required - optional)
    if unknown:
        raise ValueError(f"{path}: unknown field(s) {', '.join(repr(k) for k in unknown)}")
    missing = sorted(required - set(value))
    if missing:
        raise ValueError(f"{path}: missing required field(s) {', '.join(repr(k) for k in missing)}")
    return value


def _num(value: object, path: str, low: float = -math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{path}: must be a finite number, got {value!r}")
    if value < low:
        raise ValueError(f"{path}: must be >= {low:g}, got {value:g}")
    return float(value)


def _vec(value: object, path: str, size: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != size:
        raise ValueError(f"{path}: must be a list of {size} numbers")
    return tuple(_num(v, f"{path}[{i}]") for i, v in enumerate(value))


def _vec3(value: object, path: str) -> Vec3:
    x, y, z = _vec(value, path, 3)
    return (x, y, z)


def _limits(value: object) -> SimLimits:
    names = set(SimLimits.__dataclass_fields__)
    raw = _obj({} if value is None else value, "vehicle", set(), names)
    return SimLimits(**{name: _num(raw[name], f"vehicle.{name}") for name in raw})


def _obstacle(value: object, index: int) -> SimBox | SimCylinder | SimSphere:
    path = f"obstacles[{index}]"
    kind = value.get("type") if isinstance(value, Mapping) else None
    if kind == "box":
        raw = _obj(value, path, {"type", "min", "max"}, set())
        low, high = _vec3(raw["min"], f"{path}.min"), _vec3(raw["max"], f"{path}.max")
        for axis in range(3):
            if high[axis] < low[axis]:
                raise ValueError(f"{path}.max[{axis}]: must be >= min[{axis}] ({low[axis]:g}), got {high[axis]:g}")
        return SimBox(min_enu_m=low, max_enu_m=high, index=index)
    if kind == "cylinder":
        raw = _obj(value, path, {"type", "center", "radius", "z_min", "z_max"}, set())
        cx, cy = _vec(raw["center"], f"{path}.center", 2)
        z_min, z_max = _num(raw["z_min"], f"{path}.z_min"), _num(raw["z_max"], f"{path}.z_max")
        if z_max < z_min:
            raise ValueError(f"{path}.z_max: must be >= z_min ({z_min:g}), got {z_max:g}")
        radius = _num(raw["radius"], f"{path}.radius", 0.0)
        return SimCylinder(center_en_m=(cx, cy), radius_m=radius, z_min_m=z_min, z_max_m=z_max, index=index)
    if kind == "sphere":
        raw = _obj(value, path, {"type", "center", "radius"}, set())
        center, radius = _vec3(raw["center"], f"{path}.center"), _num(raw["radius"], f"{path}.radius", 0.0)
        return SimSphere(center_enu_m=center, radius_m=radius, index=index)
    raise ValueError(f"{path}.type: must be 'box', 'cylinder' or 'sphere', got {kind!r}")


def _dynamic(value: object, path: str) -> SimDynamic:
    raw = _obj(value, path, {"id", "radius_m", "center", "motion"}, set())
    motion = _obj(raw["motion"], f"{path}.motion", {"type", "radius_m", "speed_mps"}, {"seed"})
    if motion["type"] != "circle":
        raise ValueError(f"{path}.motion.type: must be 'circle', got {motion['type']!r}")
    low, high = _vec(motion["speed_mps"], f"{path}.motion.speed_mps", 2)
    if not 0.0 <= low <= high:
        raise ValueError(f"{path}.motion.speed_mps: must be [low, high] with 0 <= low <= high, got [{low:g}, {high:g}]")
    seed = motion.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{path}.motion.seed: must be a non-negative integer, got {seed!r}")
    if not isinstance(raw["id"], str) or not raw["id"]:
        raise ValueError(f"{path}.id: must be a non-empty string, got {raw['id']!r}")
    radius = _num(raw["radius_m"], f"{path}.radius_m", 0.0)
    if radius <= 0.0:
        raise ValueError(f"{path}.radius_m: must be > 0, got {radius:g}")
    return SimDynamic(
        id=raw["id"],
        radius_m=radius,
        center_enu_m=_vec3(raw["center"], f"{path}.center"),
        circle_radius_m=_num(motion["radius_m"], f"{path}.motion.radius_m", 0.0),
        speed_low_mps=low,
        speed_high_mps=high,
        seed=seed,
    )


def _list(value: object, path: str) -> list[object]:
    if not isinstance(value, list):
        raise ValueError(f"{path}: must be a list, got {type(value).__name__}")
    return value


_REQUIRED = {"format", "bounds", "start", "goal", "home"}
_OPTIONAL = {"name", "note", "frame", "resolution_m", "vehicle", "obstacles", "dynamic_obstacles"}


def _home(value: object) -> SimHome:
    raw = _obj(value, "home", {"lat_deg", "lon_deg"}, {"alt_amsl_m"})
    lat, lon = _num(raw["lat_deg"], "home.lat_deg"), _num(raw["lon_deg"], "home.lon_deg")
    if not -90.0 <= lat <= 90.0:
        raise ValueError(f"home.lat_deg: must be in [-90, 90], got {lat:g}")
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"home.lon_deg: must be in [-180, 180], got {lon:g}")
    return SimHome(lat_deg=lat, lon_deg=lon, alt_amsl_m=_num(raw.get("alt_amsl_m", 0.0), "home.alt_amsl_m"))


def _parse(data: object) -> SimScenario:
    raw = _obj(data, "scenario", _REQUIRED, _OPTIONAL)
    if raw["format"] != "msf-scenario/1":
        raise ValueError(f"format: must be 'msf-scenario/1', got {raw['format']!r}")
    if raw.get("frame", "ENU") != "ENU":
        raise ValueError(f"frame: must be 'ENU', got {raw['frame']!r}")
    bounds = _obj(raw["bounds"], "bounds", {"min", "max"}, set())
    low, high = _vec3(bounds["min"], "bounds.min"), _vec3(bounds["max"], "bounds.max")
    for axis in range(3):
        if high[axis] <= low[axis]:
            raise ValueError(f"bounds.max[{axis}]: must be > bounds.min[{axis}] ({low[axis]:g}), got {high[axis]:g}")
    start = _vec3(raw["start"], "start")
    _vec3(raw["goal"], "goal")
    for axis in range(3):
        if not low[axis] <= start[axis] <= high[axis]:
            raise ValueError(
                f"start[{axis}]: must be inside the bounds [{low[axis]:g}, {high[axis]:g}], got {start[axis]:g}"
            )
    shapes = [_obstacle(o, i) for i, o in enumerate(_list(raw.get("obstacles", []), "obstacles"))]
    dynamic = tuple(
        _dynamic(o, f"dynamic_obstacles[{i}]")
        for i, o in enumerate(_list(raw.get("dynamic_obstacles", []), "dynamic_obstacles"))
    )
    if len({d.id for d in dynamic}) != len(dynamic):
        raise ValueError("dynamic_obstacles: ids must be unique")
    name = raw.get("name", "")
    if not isinstance(name, str):
        raise ValueError(f"name: must be a string, got {type(name).__name__}")
    return SimScenario(
        name=name,
        bounds_min_enu_m=low,
        bounds_max_enu_m=high,
        start_enu_m=start,
        home=_home(raw["home"]),
        limits=_limits(raw.get("vehicle")),
        boxes=tuple(s for s in shapes if isinstance(s, SimBox)),
        cylinders=tuple(s for s in shapes if isinstance(s, SimCylinder)),
        spheres=tuple(s for s in shapes if isinstance(s, SimSphere)),
        dynamic=dynamic,
    )


def _reject_constant(token: str) -> float:
    raise ValueError(f"scenario: non-finite number {token} is not allowed")


def read_scenario(source: str | Path | Mapping[str, Any]) -> SimScenario:
    """Read and validate a scenario file (or an already parsed mapping).

    Raises
    ------
    ValueError
        With a one-line message naming the field.
    """
    if isinstance(source, Mapping):
        return _parse(source)
    try:
        text = Path(source).read_text(encoding="utf-8")
    except OSError as error:
        raise ValueError(f"scenario: cannot read {str(source)!r}: {error.strerror or error}") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise ValueError(f"scenario: invalid JSON at line {error.lineno}: {error.msg}") from None
    return _parse(data)
