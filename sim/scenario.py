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

from sim.motion import SimCircle, SimErratic, SimLine, SimMotion, SimWaypoints

__all__ = [
    "SimBox",
    "SimCylinder",
    "SimDynamic",
    "SimHome",
    "SimLimits",
    "SimScenario",
    "SimSphere",
    "SimTraffic",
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
    """A sphere of ``radius_m`` whose centre follows ``motion`` (``sim.motion``); ``id`` is its ADS-B callsign."""

    id: str
    radius_m: float
    motion: SimMotion


@dataclass(frozen=True, kw_only=True)
class SimTraffic:
    """The ``traffic`` block: ADSB_VEHICLE report rate, latency, Gaussian noise, dropout probability, seed."""

    rate_hz: float = 2.0
    latency_s: float = 0.0
    pos_sigma_m: float = 0.0
    vel_sigma_mps: float = 0.0
    dropout: float = 0.0
    seed: int = 0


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
    traffic: SimTraffic = SimTraffic()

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


def _seed(value: object, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"{path}: must be a non-negative integer, got {value!r}")
    return value


def _circle(motion: Mapping[str, Any], path: str, center: Vec3) -> SimCircle:
    raw = _obj(motion, path, {"type", "radius_m", "speed_mps"}, {"seed"})
    low, high = _vec(raw["speed_mps"], f"{path}.speed_mps", 2)
    if not 0.0 <= low <= high:
        raise ValueError(f"{path}.speed_mps: must be [low, high] with 0 <= low <= high, got [{low:g}, {high:g}]")
    return SimCircle(
        center_enu_m=center,
        radius_m=_num(raw["radius_m"], f"{path}.radius_m", 0.0),
        speed_low_mps=low,
        speed_high_mps=high,
        seed=_seed(raw.get("seed", 0), f"{path}.seed"),
    )


def _start(value: object, path: str, low: Vec3, high: Vec3) -> Vec3:
    start = _vec3(value, path)
    for axis in range(3):
        if not low[axis] <= start[axis] <= high[axis]:
            raise ValueError(
                f"{path}[{axis}]: must lie in the bounds less the radius [{low[axis]:g}, {high[axis]:g}], "
                f"got {start[axis]:g}"
            )
    return start


def _waypoints(motion: Mapping[str, Any], path: str) -> SimWaypoints:
    raw = _obj(motion, path, {"type", "points", "speed_mps"}, {"dwell_s", "loop"})
    if not isinstance(raw["points"], list) or not raw["points"]:
        raise ValueError(f"{path}.points: must be a non-empty list of points")
    points = tuple(_vec3(p, f"{path}.points[{j}]") for j, p in enumerate(raw["points"]))
    dwell = raw.get("dwell_s", [0] * len(points))
    if not isinstance(dwell, list) or len(dwell) != len(points):
        raise ValueError(f"{path}.dwell_s: needs exactly one entry per point ({len(points)})")
    if not isinstance(raw.get("loop", False), bool):
        raise ValueError(f"{path}.loop: must be a boolean, got {raw['loop']!r}")
    speed = _num(raw["speed_mps"], f"{path}.speed_mps", 0.0)
    if speed <= 0.0:
        raise ValueError(f"{path}.speed_mps: must be > 0, got {speed:g}")
    return SimWaypoints(
        points_enu_m=points,
        speed_mps=speed,
        dwell_s=tuple(_num(d, f"{path}.dwell_s[{j}]", 0.0) for j, d in enumerate(dwell)),
        loop=bool(raw.get("loop", False)),
    )


def _erratic(motion: Mapping[str, Any], path: str, low: Vec3, high: Vec3) -> SimErratic:
    raw = _obj(motion, path, {"type", "start", "speed_mps", "period_s", "turn_max_deg"}, {"climb_mps", "seed"})
    period = _num(raw["period_s"], f"{path}.period_s", 0.01)
    turn = _num(raw["turn_max_deg"], f"{path}.turn_max_deg", 0.0)
    if turn > 180.0:
        raise ValueError(f"{path}.turn_max_deg: must be <= 180, got {turn:g}")
    return SimErratic(
        start_enu_m=_start(raw["start"], f"{path}.start", low, high),
        speed_mps=_num(raw["speed_mps"], f"{path}.speed_mps", 0.0),
        period_s=period,
        turn_max_deg=turn,
        climb_mps=_num(raw.get("climb_mps", 0.0), f"{path}.climb_mps", 0.0),
        seed=_seed(raw.get("seed", 0), f"{path}.seed"),
        low_enu_m=low,
        high_enu_m=high,
    )


def _dynamic(value: object, path: str, bounds: tuple[Vec3, Vec3]) -> SimDynamic:
    raw = _obj(value, path, {"id", "radius_m", "motion"}, {"center"})
    ident = raw["id"]
    if not isinstance(ident, str) or not 1 <= len(ident) <= 8 or not ident.isascii():
        raise ValueError(f"{path}.id: must be a callsign of 1 to 8 ASCII characters, got {ident!r}")
    radius = _num(raw["radius_m"], f"{path}.radius_m", 0.0)
    if radius <= 0.0:
        raise ValueError(f"{path}.radius_m: must be > 0, got {radius:g}")
    motion = raw["motion"]
    if not isinstance(motion, Mapping):
        raise ValueError(f"{path}.motion: must be an object, got {type(motion).__name__}")
    kind = motion.get("type")
    if kind == "circle":
        if "center" not in raw:
            raise ValueError(f"{path}: missing required field(s) 'center' for a circle")
        return SimDynamic(
            id=ident, radius_m=radius, motion=_circle(motion, f"{path}.motion", _vec3(raw["center"], f"{path}.center"))
        )
    if kind not in ("line", "waypoints", "erratic"):
        raise ValueError(f"{path}.motion.type: must be 'circle', 'line', 'waypoints' or 'erratic', got {kind!r}")
    if "center" in raw:
        raise ValueError(f"{path}.center: not allowed with a {kind!r} motion (circle only)")
    if kind == "waypoints":
        return SimDynamic(id=ident, radius_m=radius, motion=_waypoints(motion, f"{path}.motion"))
    lo, hi = bounds
    low = (lo[0] + radius, lo[1] + radius, lo[2] + radius)
    high = (hi[0] - radius, hi[1] - radius, hi[2] - radius)
    if any(high[axis] < low[axis] for axis in range(3)):
        raise ValueError(f"{path}.radius_m: too large for the bounds (more than half an extent), got {radius:g}")
    if kind == "erratic":
        return SimDynamic(id=ident, radius_m=radius, motion=_erratic(motion, f"{path}.motion", low, high))
    line = _obj(motion, f"{path}.motion", {"type", "start", "velocity_mps"}, set())
    moved = SimLine(
        start_enu_m=_start(line["start"], f"{path}.motion.start", low, high),
        velocity_enu_mps=_vec3(line["velocity_mps"], f"{path}.motion.velocity_mps"),
        low_enu_m=low,
        high_enu_m=high,
    )
    return SimDynamic(id=ident, radius_m=radius, motion=moved)


def _traffic(value: object) -> SimTraffic:
    names = {"rate_hz", "latency_s", "pos_sigma_m", "vel_sigma_mps", "dropout", "seed"}
    raw = _obj({} if value is None else value, "traffic", set(), names)
    values = {n: _num(raw[n], f"traffic.{n}", 0.0) for n in sorted(names - {"seed"}) if n in raw}
    if values.get("rate_hz", 1.0) <= 0.0:
        raise ValueError(f"traffic.rate_hz: must be > 0, got {values['rate_hz']:g}")
    if values.get("dropout", 0.0) > 1.0:
        raise ValueError(f"traffic.dropout: must be a probability in [0, 1], got {values['dropout']:g}")
    return SimTraffic(**values, seed=_seed(raw.get("seed", 0), "traffic.seed"))


def _list(value: object, path: str) -> list[object]:
    if not isinstance(value, list):
        raise ValueError(f"{path}: must be a list, got {type(value).__name__}")
    return value


_REQUIRED = {"format", "bounds", "start", "goal", "home"}
_OPTIONAL = {"name", "note", "frame", "resolution_m", "vehicle", "obstacles", "dynamic_obstacles", "traffic"}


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
        _dynamic(o, f"dynamic_obstacles[{i}]", (low, high))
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
        traffic=_traffic(raw.get("traffic")),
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
