"""Static worlds of the benchmark tiers, each with a start and a goal drawn from the episode's generator.

- ``paper-map1`` (T0): the paper's map 1 with its start and goal, as in the paper's dynamic scene.
- ``open`` (T1, T2, T4): a free 40 x 40 x 10 m box, start and goal 28-34 m apart.
- ``paper-map4..6`` (T3, T5): the paper's dense maps, start and goal drawn 30-45 m apart in free space.
- ``corridor`` (T5): a 6 m wide, 6 m high, 46 m long corridor (the bounds) with thin pillars.
- ``doors`` (T6): a full-height wall across a 36 x 24 x 6 m box with two 2.4 m square windows 8-14 m apart.

Every builder returns a complete ``msf-scenario/1`` mapping without moving obstacles; its start and goal are
valid (the loader checks them) and so are their vertical columns down to the floor (``column_clearance``: the
vehicle takes off straight up to the start and lands straight down from the goal); planning may still fail, and
the caller then draws again.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from planners import Scenario, load_scenario
from planners.geometry import pack_obstacles
from planners.world_kernels import min_segment_clearance

__all__ = [
    "DENSE_MAPS",
    "HOME",
    "VEHICLE",
    "column_clearance",
    "corridor_world",
    "dense_world",
    "doors_world",
    "map1_world",
    "open_world",
]

HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0}
VEHICLE = {
    "radius_m": 0.3,
    "safety_margin_m": 0.2,
    "cruise_speed_mps": 2.0,
    "max_speed_mps": 5.0,
    "min_speed_mps": 0.0,
    "max_accel_mps2": 3.0,
    "max_yaw_rate_dps": 90.0,
    "max_turn_deg": 90.0,
    "max_pitch_deg": 45.0,
}
DENSE_MAPS = ("paper-map4", "paper-map5", "paper-map6")


def _world(
    name: str, size: tuple[float, float, float], start: list[float], goal: list[float], obstacles: list[Any]
) -> dict[str, Any]:
    return {
        "format": "msf-scenario/1",
        "name": name,
        "frame": "ENU",
        "bounds": {"min": [0.0, 0.0, 0.0], "max": list(size)},
        "resolution_m": 1.0,
        "start": [round(v, 3) for v in start],
        "goal": [round(v, 3) for v in goal],
        "home": dict(HOME),
        "vehicle": dict(VEHICLE),
        "obstacles": obstacles,
        "dynamic_obstacles": [],
    }


def map1_world(maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """The paper's map 1 with its own start and goal (``rng`` unused: kept for a uniform signature)."""
    world = copy.deepcopy(dict(maps["paper-map1"]))
    world.pop("dynamic_obstacles", None)
    world["dynamic_obstacles"] = []
    return world


def open_world(maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """A free 40 x 40 x 10 m box; start and goal 28-34 m apart at 2-5 m height."""
    while True:
        start = rng.uniform([3.0, 3.0, 2.0], [37.0, 37.0, 5.0])
        heading = rng.uniform(0.0, 2.0 * math.pi)
        reach = rng.uniform(28.0, 34.0)
        goal = start + np.array([reach * math.cos(heading), reach * math.sin(heading), 0.0])
        goal[2] = rng.uniform(2.0, 5.0)
        if np.all(goal[:2] >= 3.0) and np.all(goal[:2] <= 37.0):
            return _world("open", (40.0, 40.0, 10.0), start.tolist(), goal.tolist(), [])


def column_clearance(scenario: Scenario, point: Any) -> float:
    """Exact surface distance (m) from the vertical segment between ``point`` and the floor below it (the
    take-off or landing column) to the static obstacles (``inf`` without any)."""
    if not scenario.obstacles:
        return math.inf
    kinds, params, aabbs = pack_obstacles(scenario.obstacles)
    top = np.asarray(point, dtype=np.float64)
    column = np.ascontiguousarray([[top[0], top[1], scenario.bounds.min_enu_m[2]], top], dtype=np.float64)
    return float(min_segment_clearance(column, kinds, params, aabbs)[0])


def _free_point(
    scenario: Mapping[str, Any], rng: np.random.Generator, low: list[float], high: list[float]
) -> list[float]:
    while True:
        point = rng.uniform(low, high).round(2).tolist()
        try:
            parsed = load_scenario({**scenario, "start": point, "goal": point})
        except ValueError:
            continue
        if column_clearance(parsed, point) < parsed.vehicle.r_safe_m:
            continue  # the vehicle could not take off (or land) there straight up (down)
        return [float(v) for v in point]


def dense_world(maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """One of the paper's maps 4-6; start and goal in free space 30-45 m apart, 2-8 m high."""
    name = DENSE_MAPS[int(rng.integers(len(DENSE_MAPS)))]
    world = copy.deepcopy(dict(maps[name]))
    world["dynamic_obstacles"] = []
    high = [float(v) - 2.0 for v in world["bounds"]["max"][:2]]
    while True:
        start = _free_point(world, rng, [2.0, 2.0, 2.0], [*high, 8.0])
        goal = _free_point(world, rng, [2.0, 2.0, 2.0], [*high, 8.0])
        if 30.0 <= math.dist(start, goal) <= 45.0:
            world["start"], world["goal"] = start, goal
            return world


def corridor_world(maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """A pillared corridor: the bounds are 46 x 6 x 6 m; 6-10 thin vertical pillars keep a 2 m lane free."""
    pillars: list[dict[str, Any]] = []
    while len(pillars) < int(rng.integers(6, 11)):
        x = float(rng.uniform(6.0, 40.0))
        if all(abs(x - p["center"][0]) > 3.0 for p in pillars):
            side = float(rng.choice([1.0, 5.0]))
            y = side + float(rng.uniform(-0.6, 0.6))
            pillars.append(
                {"type": "cylinder", "center": [round(x, 2), round(y, 2)], "radius": 0.4, "z_min": 0.0, "z_max": 6.0}
            )
    start = [2.0, float(rng.uniform(2.5, 3.5)), float(rng.uniform(2.0, 4.0))]
    goal = [44.0, float(rng.uniform(2.5, 3.5)), float(rng.uniform(2.0, 4.0))]
    return _world("corridor", (46.0, 6.0, 6.0), start, goal, pillars)


DOOR_M = 2.4
WALL_X = (17.0, 18.0)


def doors_world(maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """A wall at x = 17-18 m across a 36 x 24 x 6 m box with two square windows (2.4 m, centred at z = 3 m)."""
    while True:
        ya, yb = sorted(rng.uniform(3.0, 21.0, size=2).round(2).tolist())
        if 8.0 <= yb - ya <= 14.0:
            break
    half, (x0, x1), top = DOOR_M / 2.0, WALL_X, 6.0
    edges = [0.0, ya - half, ya + half, yb - half, yb + half, 24.0]
    wall = [
        {"type": "box", "min": [x0, edges[0], 0.0], "max": [x1, edges[1], top]},
        {"type": "box", "min": [x0, edges[2], 0.0], "max": [x1, edges[3], top]},
        {"type": "box", "min": [x0, edges[4], 0.0], "max": [x1, edges[5], top]},
    ]
    for y in (ya, yb):
        wall.append({"type": "box", "min": [x0, y - half, 0.0], "max": [x1, y + half, 3.0 - half]})
        wall.append({"type": "box", "min": [x0, y - half, 3.0 + half], "max": [x1, y + half, top]})
    start = [float(rng.uniform(2.0, 5.0)), float(rng.uniform(3.0, 21.0)), 3.0]
    goal = [float(rng.uniform(31.0, 34.0)), float(rng.uniform(3.0, 21.0)), 3.0]
    world = _world("doors", (36.0, 24.0, 6.0), start, goal, wall)
    world["note"] = f"doors at y = {ya:g} and {yb:g} m"
    return world
