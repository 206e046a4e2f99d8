"""Scenario model and loader for the ``msf-scenario/1`` format.

A scenario is the world (bounds, static and moving obstacles), the task (start, goal) and the vehicle limits,
all in local ENU metres relative to ``home`` (see ``scenarios/README.md``). ``load_scenario`` validates every
field and raises ``ValueError`` naming the field and what is wrong; it never returns a half-valid scenario.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.dynamic import CircleMotion, ErraticMotion, LineMotion, Motion, WaypointsMotion, motion_states

__all__ = [
    "MAX_COORD_M",
    "MIN_RESOLUTION_M",
    "Bounds",
    "Box",
    "Cylinder",
    "DynamicObstacle",
    "Home",
    "NonFinite",
    "Obstacle",
    "Scenario",
    "Sphere",
    "Traffic",
    "VehicleLimits",
    "find_non_finite",
    "load_scenario",
    "scenario_to_dict",
]

FORMAT = "msf-scenario/1"

MAX_COORD_M = 1.0e6
"""Largest magnitude of any number in a scenario, above all its coordinates and sizes (m): a local ENU frame
about ``home`` is a tangent plane, useless long before 1000 km, and within it the kernels' arithmetic stays far
more precise than their 1e-9 m tolerances need. Speeds, rates and times have the same bound."""

MIN_TURN_DEG = 1.0
"""Smallest ``vehicle.max_turn_deg``: smoothing draws arcs in chords of at most this turn, so a smaller one would
make millions of points per corner."""

MIN_PITCH_DEG = 0.1
"""Smallest ``vehicle.max_pitch_deg``: a climb move then runs 573 cells for one up (``planners.neighbourhood``)."""

MIN_RESOLUTION_M = 1.0e-3
"""Smallest grid resolution (m). Together with ``MAX_COORD_M`` it keeps every lattice count finite; the
planner's lattice limits (``planners.admission``) then refuse the large ones with their size."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class Bounds:
    """The flyable axis-aligned box, ENU metres."""

    min_enu_m: Vec3
    max_enu_m: Vec3


@dataclass(frozen=True, kw_only=True)
class Home:
    """Geodetic origin of the local ENU frame (WGS84); ``alt_amsl_m`` is the ground at home."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True, kw_only=True)
class VehicleLimits:
    """The vehicle block: size, clearance and kinematic limits (paper eqs. 33-36)."""

    radius_m: float = 0.3
    safety_margin_m: float = 0.2
    cruise_speed_mps: float = 2.0
    max_speed_mps: float = 5.0
    min_speed_mps: float = 0.0
    max_accel_mps2: float = 3.0
    max_yaw_rate_dps: float = 90.0
    max_turn_deg: float = 90.0
    max_pitch_deg: float = 45.0

    @property
    def r_safe_m(self) -> float:
        """Clearance every point of the path keeps from every obstacle surface."""
        return self.radius_m + self.safety_margin_m


@dataclass(frozen=True, kw_only=True)
class Box:
    """Axis-aligned box between two corners, ENU metres."""

    min_enu_m: Vec3
    max_enu_m: Vec3


@dataclass(frozen=True, kw_only=True)
class Cylinder:
    """Vertical cylinder: circular footprint about ``center_en_m`` from ``z_min_m`` to ``z_max_m``."""

    center_en_m: tuple[float, float]
    radius_m: float
    z_min_m: float
    z_max_m: float


@dataclass(frozen=True, kw_only=True)
class Sphere:
    """Sphere about ``center_enu_m``."""

    center_enu_m: Vec3
    radius_m: float


Obstacle = Box | Cylinder | Sphere


@dataclass(frozen=True, kw_only=True)
class DynamicObstacle:
    """A sphere of ``radius_m`` whose centre follows ``motion`` (``planners.dynamic``); ``id`` is its ADS-B callsign.

    Positions are a pure function of the obstacle and the simulation time; it never reacts to the vehicle.
    """

    id: str
    radius_m: float
    motion: Motion

    def states(self, t_s: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Centre positions (ENU m) and velocities (ENU m/s), ``(n, 3)`` each, at the times ``t_s`` (s, >= 0)."""
        return motion_states(self.motion, t_s)

    def position_enu_m(self, t_s: float) -> npt.NDArray[np.float64]:
        """Centre position at time ``t_s`` >= 0, ENU m, shape ``(3,)``."""
        return np.asarray(motion_states(self.motion, t_s)[0][0], dtype=np.float64)

    def velocity_enu_mps(self, t_s: float) -> npt.NDArray[np.float64]:
        """Centre velocity at time ``t_s`` >= 0 (right-continuous), ENU m/s, shape ``(3,)``."""
        return np.asarray(motion_states(self.motion, t_s)[1][0], dtype=np.float64)


@dataclass(frozen=True, kw_only=True)
class Traffic:
    """How the simulator reports moving obstacles as ADSB_VEHICLE: report rate, latency, noise, dropout."""

    rate_hz: float = 2.0
    latency_s: float = 0.0
    pos_sigma_m: float = 0.0
    vel_sigma_mps: float = 0.0
    dropout: float = 0.0
    seed: int = 0


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """One validated ``msf-scenario/1`` document."""

    name: str
    note: str
    bounds: Bounds
    resolution_m: float
    start_enu_m: Vec3
    goal_enu_m: Vec3
    home: Home
    vehicle: VehicleLimits
    obstacles: tuple[Obstacle, ...]
    dynamic_obstacles: tuple[DynamicObstacle, ...] = field(default=())
    traffic: Traffic = field(default_factory=Traffic)


# ---------------------------------------------------------------------------------------------------------------
# Validation helpers: each names the JSON path of the field it checks.


def _fail(path: str, problem: str) -> ValueError:
    return ValueError(f"{path}: {problem}")


def _obj(value: object, path: str, required: set[str], optional: set[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _fail(path, f"must be an object, got {type(value).__name__}")
    unknown = sorted(set(value) - required - optional)
    if unknown:
        raise _fail(path, f"unknown field(s) {', '.join(repr(k) for k in unknown)}")
    missing = sorted(required - set(value))
    if missing:
        raise _fail(path, f"missing required field(s) {', '.join(repr(k) for k in missing)}")
    return value


def _num(
    value: object, path: str, *, positive: bool = False, non_negative: bool = False, limit: float = MAX_COORD_M
) -> float:
    if isinstance(value, NonFinite):
        raise _fail(path, f"{value.token} is not a finite number")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(path, f"must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:
        raise _fail(path, f"must be finite, got an integer of {len(str(abs(value)))} digits") from None
    if not math.isfinite(number):
        raise _fail(path, f"must be finite, got {value!r}")
    if abs(number) > limit:
        raise _fail(path, f"must be at most {limit:g} in magnitude (the limit of a local ENU frame), got {number:g}")
    if positive and number <= 0.0:
        raise _fail(path, f"must be > 0, got {number:g}")
    if non_negative and number < 0.0:
        raise _fail(path, f"must be >= 0, got {number:g}")
    return number


def _vec(value: object, path: str, size: int) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != size:
        raise _fail(path, f"must be a list of {size} numbers")
    return tuple(_num(v, f"{path}[{i}]") for i, v in enumerate(value))


def _vec3(value: object, path: str) -> Vec3:
    x, y, z = _vec(value, path, 3)
    return (x, y, z)


def _text(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise _fail(path, f"must be a string, got {type(value).__name__}")
    return value


def _in_range(number: float, path: str, low: float, high: float) -> float:
    if not low <= number <= high:
        raise _fail(path, f"must be in [{low:g}, {high:g}], got {number:g}")
    return number


# ---------------------------------------------------------------------------------------------------------------
# Blocks


def _bounds(value: object) -> Bounds:
    raw = _obj(value, "bounds", {"min", "max"}, set())
    low = _vec3(raw["min"], "bounds.min")
    high = _vec3(raw["max"], "bounds.max")
    for axis, (a, b) in enumerate(zip(low, high, strict=True)):
        if b <= a:
            raise _fail(f"bounds.max[{axis}]", f"must be greater than bounds.min[{axis}] ({a:g}), got {b:g}")
    return Bounds(min_enu_m=low, max_enu_m=high)


def _home(value: object) -> Home:
    raw = _obj(value, "home", {"lat_deg", "lon_deg"}, {"alt_amsl_m"})
    lat = _in_range(_num(raw["lat_deg"], "home.lat_deg"), "home.lat_deg", -90.0, 90.0)
    lon = _in_range(_num(raw["lon_deg"], "home.lon_deg"), "home.lon_deg", -180.0, 180.0)
    alt = _num(raw.get("alt_amsl_m", 0.0), "home.alt_amsl_m")
    return Home(lat_deg=lat, lon_deg=lon, alt_amsl_m=alt)


_VEHICLE_DEFAULTS = VehicleLimits()
_STRICTLY_POSITIVE = {"cruise_speed_mps", "max_speed_mps", "max_accel_mps2", "max_yaw_rate_dps"}
_ANGLES = {"max_turn_deg": (MIN_TURN_DEG, 180.0), "max_pitch_deg": (MIN_PITCH_DEG, 90.0)}


def _vehicle(value: object) -> VehicleLimits:
    names = set(VehicleLimits.__dataclass_fields__)
    raw = _obj(value if value is not None else {}, "vehicle", set(), names)
    values: dict[str, float] = {}
    for name in sorted(names):
        path = f"vehicle.{name}"
        number = _num(raw.get(name, getattr(_VEHICLE_DEFAULTS, name)), path, non_negative=True)
        if name in _STRICTLY_POSITIVE and number <= 0.0:
            raise _fail(path, f"must be > 0, got {number:g}")
        if name in _ANGLES:
            low, high = _ANGLES[name]
            if not low <= number <= high:
                raise _fail(path, f"must be in [{low:g}, {high:g}] degrees, got {number:g}")
        values[name] = number
    if values["min_speed_mps"] > values["max_speed_mps"]:
        raise _fail("vehicle.min_speed_mps", f"must not exceed vehicle.max_speed_mps ({values['max_speed_mps']:g})")
    if not values["min_speed_mps"] <= values["cruise_speed_mps"] <= values["max_speed_mps"]:
        raise _fail(
            "vehicle.cruise_speed_mps",
            f"must be within [min_speed_mps, max_speed_mps] = [{values['min_speed_mps']:g}, "
            f"{values['max_speed_mps']:g}], got {values['cruise_speed_mps']:g}",
        )
    return VehicleLimits(**values)


def _obstacle(value: object, path: str) -> Obstacle:
    if not isinstance(value, Mapping):
        raise _fail(path, f"must be an object, got {type(value).__name__}")
    kind = value.get("type")
    if kind == "box":
        raw = _obj(value, path, {"type", "min", "max"}, set())
        low, high = _vec3(raw["min"], f"{path}.min"), _vec3(raw["max"], f"{path}.max")
        for axis in range(3):
            if high[axis] < low[axis]:
                raise _fail(f"{path}.max[{axis}]", f"negative size: max {high[axis]:g} < min {low[axis]:g}")
        return Box(min_enu_m=low, max_enu_m=high)
    if kind == "cylinder":
        raw = _obj(value, path, {"type", "center", "radius", "z_min", "z_max"}, set())
        cx, cy = _vec(raw["center"], f"{path}.center", 2)
        radius = _num(raw["radius"], f"{path}.radius", non_negative=True)
        z_min, z_max = _num(raw["z_min"], f"{path}.z_min"), _num(raw["z_max"], f"{path}.z_max")
        if z_max < z_min:
            raise _fail(f"{path}.z_max", f"negative height: z_max {z_max:g} < z_min {z_min:g}")
        return Cylinder(center_en_m=(cx, cy), radius_m=radius, z_min_m=z_min, z_max_m=z_max)
    if kind == "sphere":
        raw = _obj(value, path, {"type", "center", "radius"}, set())
        center = _vec3(raw["center"], f"{path}.center")
        return Sphere(center_enu_m=center, radius_m=_num(raw["radius"], f"{path}.radius", non_negative=True))
    raise _fail(f"{path}.type", f"unknown obstacle type {kind!r} (expected 'box', 'cylinder' or 'sphere')")


def _seed(value: object, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _fail(path, f"must be a non-negative integer, got {value!r}")
    return value


def _inside(point: Vec3, low: Vec3, high: Vec3, path: str) -> Vec3:
    for axis in range(3):
        if not low[axis] <= point[axis] <= high[axis]:
            raise _fail(
                f"{path}[{axis}]",
                f"must be within the bounds shrunk by the radius [{low[axis]:g}, {high[axis]:g}], got {point[axis]:g}",
            )
    return point


def _circle_motion(raw: Mapping[str, Any], path: str, center: Vec3) -> CircleMotion:
    motion = _obj(raw, path, {"type", "radius_m", "speed_mps"}, {"seed"})
    low, high = _vec(motion["speed_mps"], f"{path}.speed_mps", 2)
    if low < 0.0 or high < low:
        raise _fail(f"{path}.speed_mps", f"must be [low, high] with 0 <= low <= high, got [{low:g}, {high:g}]")
    return CircleMotion(
        center_enu_m=center,
        radius_m=_num(motion["radius_m"], f"{path}.radius_m", non_negative=True),
        speed_range_mps=(low, high),
        seed=_seed(motion.get("seed", 0), f"{path}.seed"),
    )


def _waypoints_motion(raw: Mapping[str, Any], path: str) -> WaypointsMotion:
    motion = _obj(raw, path, {"type", "points", "speed_mps"}, {"dwell_s", "loop"})
    points = motion["points"]
    if not isinstance(points, list) or not points:
        raise _fail(f"{path}.points", "must be a non-empty list of [x, y, z] points")
    pts = tuple(_vec3(p, f"{path}.points[{j}]") for j, p in enumerate(points))
    dwell = motion.get("dwell_s", [0.0] * len(pts))
    if not isinstance(dwell, list) or len(dwell) != len(pts):
        raise _fail(f"{path}.dwell_s", f"must be a list with one entry per point ({len(pts)})")
    loop = motion.get("loop", False)
    if not isinstance(loop, bool):
        raise _fail(f"{path}.loop", f"must be true or false, got {loop!r}")
    return WaypointsMotion(
        points_enu_m=pts,
        speed_mps=_num(motion["speed_mps"], f"{path}.speed_mps", positive=True),
        dwell_s=tuple(_num(d, f"{path}.dwell_s[{j}]", non_negative=True) for j, d in enumerate(dwell)),
        loop=loop,
    )


def _erratic_motion(raw: Mapping[str, Any], path: str, low: Vec3, high: Vec3) -> ErraticMotion:
    required = {"type", "start", "speed_mps", "period_s", "turn_max_deg"}
    motion = _obj(raw, path, required, {"climb_mps", "seed"})
    period = _num(motion["period_s"], f"{path}.period_s")
    if period < MIN_PERIOD_S:
        raise _fail(f"{path}.period_s", f"must be >= {MIN_PERIOD_S:g} s, got {period:g}")
    turn = _in_range(_num(motion["turn_max_deg"], f"{path}.turn_max_deg"), f"{path}.turn_max_deg", 0.0, 180.0)
    return ErraticMotion(
        start_enu_m=_inside(_vec3(motion["start"], f"{path}.start"), low, high, f"{path}.start"),
        speed_mps=_num(motion["speed_mps"], f"{path}.speed_mps", non_negative=True),
        period_s=period,
        turn_max_deg=turn,
        climb_mps=_num(motion.get("climb_mps", 0.0), f"{path}.climb_mps", non_negative=True),
        seed=_seed(motion.get("seed", 0), f"{path}.seed"),
        box_min_enu_m=low,
        box_max_enu_m=high,
    )


MOTION_TYPES = ("circle", "line", "waypoints", "erratic")
MIN_PERIOD_S = 0.01  # erratic: a shorter period would mean millions of draws per simulated minute


def _callsign(value: object, path: str) -> str:
    text = _text(value, path)
    if not 1 <= len(text) <= 8 or not text.isascii():
        raise _fail(path, f"must be 1 to 8 ASCII characters (the ADS-B callsign), got {text!r}")
    return text


def _dynamic(value: object, path: str, bounds: Bounds) -> DynamicObstacle:
    raw = _obj(value, path, {"id", "radius_m", "motion"}, {"center"})
    ident = _callsign(raw["id"], f"{path}.id")
    radius = _num(raw["radius_m"], f"{path}.radius_m", positive=True)
    motion = raw["motion"]
    if not isinstance(motion, Mapping):
        raise _fail(f"{path}.motion", f"must be an object, got {type(motion).__name__}")
    kind = motion.get("type")
    if kind not in MOTION_TYPES:
        raise _fail(f"{path}.motion.type", f"unknown motion type {kind!r} (expected {', '.join(MOTION_TYPES)})")
    if kind == "circle":
        if "center" not in raw:
            raise _fail(path, "missing required field(s) 'center' (a circle motion needs it)")
        moved: Motion = _circle_motion(motion, f"{path}.motion", _vec3(raw["center"], f"{path}.center"))
        return DynamicObstacle(id=ident, radius_m=radius, motion=moved)
    if "center" in raw:
        raise _fail(f"{path}.center", f"only a circle motion has a center, not {kind!r}")
    if kind == "waypoints":
        return DynamicObstacle(id=ident, radius_m=radius, motion=_waypoints_motion(motion, f"{path}.motion"))
    low = tuple(v + radius for v in bounds.min_enu_m)
    high = tuple(v - radius for v in bounds.max_enu_m)
    if any(h < lo for lo, h in zip(low, high, strict=True)):
        raise _fail(f"{path}.radius_m", f"must be at most half the smallest extent of the bounds, got {radius:g}")
    box_low, box_high = (low[0], low[1], low[2]), (high[0], high[1], high[2])
    if kind == "erratic":
        moved = _erratic_motion(motion, f"{path}.motion", box_low, box_high)
    else:
        line = _obj(motion, f"{path}.motion", {"type", "start", "velocity_mps"}, set())
        moved = LineMotion(
            start_enu_m=_inside(
                _vec3(line["start"], f"{path}.motion.start"), box_low, box_high, f"{path}.motion.start"
            ),
            velocity_enu_mps=_vec3(line["velocity_mps"], f"{path}.motion.velocity_mps"),
            box_min_enu_m=box_low,
            box_max_enu_m=box_high,
        )
    return DynamicObstacle(id=ident, radius_m=radius, motion=moved)


def _traffic(value: object) -> Traffic:
    raw = _obj({} if value is None else value, "traffic", set(), set(Traffic.__dataclass_fields__))
    defaults = Traffic()
    rate = _num(raw.get("rate_hz", defaults.rate_hz), "traffic.rate_hz", positive=True)
    values = {
        name: _num(raw.get(name, getattr(defaults, name)), f"traffic.{name}", non_negative=True)
        for name in ("latency_s", "pos_sigma_m", "vel_sigma_mps", "dropout")
    }
    _in_range(values["dropout"], "traffic.dropout", 0.0, 1.0)
    return Traffic(rate_hz=rate, **values, seed=_seed(raw.get("seed", 0), "traffic.seed"))


def _list(value: object, path: str) -> list[object]:
    if not isinstance(value, list):
        raise _fail(path, f"must be a list, got {type(value).__name__}")
    return value


_TOP_REQUIRED = {"format", "bounds", "start", "goal", "home"}
_TOP_OPTIONAL = {"name", "note", "frame", "resolution_m", "vehicle", "obstacles", "dynamic_obstacles", "traffic"}


def _point_in_bounds(point: Vec3, bounds: Bounds, path: str) -> None:
    for axis, (p, low, high) in enumerate(zip(point, bounds.min_enu_m, bounds.max_enu_m, strict=True)):
        if p < low:
            raise _fail(f"{path}[{axis}]", f"outside the bounds by {low - p:g} m ({p:g} < bounds.min {low:g})")
        if p > high:
            raise _fail(f"{path}[{axis}]", f"outside the bounds by {p - high:g} m ({p:g} > bounds.max {high:g})")


def _point_distance(point: Vec3, obstacle: Obstacle) -> float:
    """Exact Euclidean distance from a point to a solid obstacle (0 inside)."""
    p = np.asarray(point, dtype=np.float64)
    if isinstance(obstacle, Box):
        low, high = np.asarray(obstacle.min_enu_m), np.asarray(obstacle.max_enu_m)
        return float(np.linalg.norm(np.maximum(np.maximum(low - p, p - high), 0.0)))
    if isinstance(obstacle, Cylinder):
        radial = max(
            math.hypot(p[0] - obstacle.center_en_m[0], p[1] - obstacle.center_en_m[1]) - obstacle.radius_m, 0.0
        )
        vertical = max(obstacle.z_min_m - p[2], p[2] - obstacle.z_max_m, 0.0)
        return math.hypot(radial, vertical)
    return max(float(np.linalg.norm(p - np.asarray(obstacle.center_enu_m))) - obstacle.radius_m, 0.0)


def _point_clear(point: Vec3, obstacles: tuple[Obstacle, ...], r_safe_m: float, path: str) -> None:
    for index, obstacle in enumerate(obstacles):
        distance = _point_distance(point, obstacle)
        if distance < r_safe_m - 1e-9:
            raise _fail(
                path,
                f"inside the clearance of obstacles[{index}] ({type(obstacle).__name__.lower()}): "
                f"{distance:.3f} m from its surface, needs {r_safe_m:g} m (short by {r_safe_m - distance:.3f} m)",
            )


def _scenario(raw_value: object) -> Scenario:
    raw = _obj(raw_value, "scenario", _TOP_REQUIRED, _TOP_OPTIONAL)
    if raw["format"] != FORMAT:
        raise _fail("format", f"must be {FORMAT!r}, got {raw['format']!r}")
    if raw.get("frame", "ENU") != "ENU":
        raise _fail("frame", f"must be 'ENU', got {raw['frame']!r}")
    bounds = _bounds(raw["bounds"])
    resolution = _num(raw.get("resolution_m", 1.0), "resolution_m", positive=True)
    if resolution < MIN_RESOLUTION_M:
        raise _fail("resolution_m", f"must be at least {MIN_RESOLUTION_M:g} m, got {resolution:g}")
    extent = min(h - lo for lo, h in zip(bounds.min_enu_m, bounds.max_enu_m, strict=True))
    if resolution > extent:
        raise _fail(
            "resolution_m", f"must not exceed the smallest extent of the bounds ({extent:g} m), got {resolution:g}"
        )
    vehicle = _vehicle(raw.get("vehicle"))
    obstacles = tuple(
        _obstacle(o, f"obstacles[{i}]") for i, o in enumerate(_list(raw.get("obstacles", []), "obstacles"))
    )
    dynamic = tuple(
        _dynamic(o, f"dynamic_obstacles[{i}]", bounds)
        for i, o in enumerate(_list(raw.get("dynamic_obstacles", []), "dynamic_obstacles"))
    )
    traffic = _traffic(raw.get("traffic"))
    ids = [d.id for d in dynamic]
    if len(set(ids)) != len(ids):
        raise _fail("dynamic_obstacles", "ids must be unique")
    start, goal = _vec3(raw["start"], "start"), _vec3(raw["goal"], "goal")
    for name, point in (("start", start), ("goal", goal)):
        _point_in_bounds(point, bounds, name)
        _point_clear(point, obstacles, vehicle.r_safe_m, name)
    return Scenario(
        name=_text(raw.get("name", ""), "name"),
        note=_text(raw.get("note", ""), "note"),
        bounds=bounds,
        resolution_m=resolution,
        start_enu_m=start,
        goal_enu_m=goal,
        home=_home(raw["home"]),
        vehicle=vehicle,
        obstacles=obstacles,
        dynamic_obstacles=dynamic,
        traffic=traffic,
    )


class NonFinite:
    """What the JSON reader makes of ``NaN``, ``Infinity`` and ``-Infinity`` (not JSON, but Python's ``json``
    accepts them): a marker the field checks report at their path, like any other bad value."""

    def __init__(self, token: str) -> None:
        self.token = token

    def __repr__(self) -> str:
        return self.token


def find_non_finite(value: object, path: tuple[str | int, ...] = ()) -> tuple[tuple[str | int, ...], str] | None:
    """The path (keys and indices) and token of the first non-finite number of a parsed JSON document in document
    order, or None: a ``NonFinite`` marker (``json.loads(text, parse_constant=NonFinite)``) or a float ``nan`` or
    ``inf``. The one check of the scenario reader and the API's JSON edge."""
    stack: list[tuple[tuple[str | int, ...], object]] = [(path, value)]
    while stack:
        where, item = stack.pop()
        if isinstance(item, NonFinite):
            return where, item.token
        if isinstance(item, float) and not math.isfinite(item):
            return where, repr(item)
        if isinstance(item, Mapping):
            stack.extend(((*where, str(k)), v) for k, v in reversed(list(item.items())))
        elif isinstance(item, list):
            stack.extend(((*where, i), v) for i, v in reversed(list(enumerate(item))))
    return None


def _field_path(parts: tuple[str | int, ...]) -> str:
    """``("start", 1)`` -> ``start[1]``, ``("vehicle", "r_safe_m")`` -> ``vehicle.r_safe_m``."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def load_scenario(source: str | Path | Mapping[str, Any]) -> Scenario:
    """Load and validate a scenario from a file path or an already-parsed mapping.

    Raises
    ------
    ValueError
        On an unreadable file, invalid JSON or any invalid field; the message starts with the field's path
        (``obstacles[3].radius: must be >= 0, got -1``).
    """
    if isinstance(source, Mapping):
        return _scenario(source)
    path = Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ValueError(f"scenario: cannot read {str(path)!r}: {error.strerror or error}") from None
    try:
        data = json.loads(text, parse_constant=NonFinite)
    except json.JSONDecodeError as error:
        raise ValueError(f"scenario: invalid JSON in {str(path)!r} at line {error.lineno}: {error.msg}") from None
    except RecursionError:
        raise ValueError(f"scenario: invalid JSON in {str(path)!r}: nested too deeply") from None
    bad = find_non_finite(data)
    if bad is not None:
        where, token = bad
        raise _fail(_field_path(where) or "scenario", f"{token} is not a finite number")  # the API edge says the same
    return _scenario(data)


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The inverse of ``load_scenario``: a JSON-ready ``msf-scenario/1`` mapping."""
    obstacles: list[dict[str, Any]] = []
    for o in scenario.obstacles:
        if isinstance(o, Box):
            obstacles.append({"type": "box", "min": list(o.min_enu_m), "max": list(o.max_enu_m)})
        elif isinstance(o, Cylinder):
            obstacles.append(
                {
                    "type": "cylinder",
                    "center": list(o.center_en_m),
                    "radius": o.radius_m,
                    "z_min": o.z_min_m,
                    "z_max": o.z_max_m,
                }
            )
        else:
            obstacles.append({"type": "sphere", "center": list(o.center_enu_m), "radius": o.radius_m})
    return {
        "format": FORMAT,
        "name": scenario.name,
        "note": scenario.note,
        "frame": "ENU",
        "bounds": {"min": list(scenario.bounds.min_enu_m), "max": list(scenario.bounds.max_enu_m)},
        "resolution_m": scenario.resolution_m,
        "start": list(scenario.start_enu_m),
        "goal": list(scenario.goal_enu_m),
        "home": {
            "lat_deg": scenario.home.lat_deg,
            "lon_deg": scenario.home.lon_deg,
            "alt_amsl_m": scenario.home.alt_amsl_m,
        },
        "vehicle": {name: getattr(scenario.vehicle, name) for name in VehicleLimits.__dataclass_fields__},
        "obstacles": obstacles,
        "dynamic_obstacles": [_dynamic_to_dict(d) for d in scenario.dynamic_obstacles],
        "traffic": {name: getattr(scenario.traffic, name) for name in Traffic.__dataclass_fields__},
    }


def _dynamic_to_dict(obstacle: DynamicObstacle) -> dict[str, Any]:
    m = obstacle.motion
    out: dict[str, Any] = {"id": obstacle.id, "radius_m": obstacle.radius_m}
    if isinstance(m, CircleMotion):
        out["center"] = list(m.center_enu_m)
        out["motion"] = {"type": "circle", "radius_m": m.radius_m, "speed_mps": list(m.speed_range_mps), "seed": m.seed}
    elif isinstance(m, LineMotion):
        out["motion"] = {"type": "line", "start": list(m.start_enu_m), "velocity_mps": list(m.velocity_enu_mps)}
    elif isinstance(m, WaypointsMotion):
        out["motion"] = {
            "type": "waypoints",
            "points": [list(p) for p in m.points_enu_m],
            "speed_mps": m.speed_mps,
            "dwell_s": list(m.dwell_s),
            "loop": m.loop,
        }
    else:
        out["motion"] = {
            "type": "erratic",
            "start": list(m.start_enu_m),
            "speed_mps": m.speed_mps,
            "period_s": m.period_s,
            "turn_max_deg": m.turn_max_deg,
            "climb_mps": m.climb_mps,
            "seed": m.seed,
        }
    return out
