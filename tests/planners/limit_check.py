"""Checks of the limit-bound battery, shared by ``test_limits`` and ``benchmarks/planner_sweep``.

- ``flight_problems``: an end check of a plan that does not reuse the pipeline's: python-fcl clearance against the
  true shapes, the vertex turns and segment pitches recomputed here, the bounds and the exact end points.
- ``reference_finds``: whether the reference search with the limits (``turn_search`` on each lattice the
  pipeline may use) finds a path that passes that check.
"""

from __future__ import annotations

import math

import numpy as np

from planners import PlanResult, Scenario
from planners.turn_search import turn_search
from planners.world import CollisionChecker, build_world
from tests.planners.fcl_oracle import ObstacleField

LATTICES = ((1.0, 0.5), (1.0, 0.0), (0.5, 0.5), (0.5, 0.0))
"""(fraction of the scenario's resolution, node offset) of the pipeline's lattices, in its order."""


def turns_deg(path: np.ndarray) -> np.ndarray:
    """Turns between consecutive segments, a segment shorter than 1e-6 m merged into the next one."""
    kept = [path[0]]
    for point in path[1:]:
        if np.linalg.norm(point - kept[-1]) >= 1e-6:
            kept.append(point)
    kept[-1] = path[-1]
    d = np.diff(np.asarray(kept), axis=0)
    if len(d) < 2:
        return np.zeros(0)
    a, b = d[:-1], d[1:]
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _pitch_deg(path: np.ndarray) -> np.ndarray:
    d = np.diff(path, axis=0)
    return np.degrees(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])))


def path_problems(scenario: Scenario, path: np.ndarray, field: ObstacleField | None = None) -> list[str]:
    """What makes the polyline unflyable (empty when it is flyable), checked independently of the pipeline."""
    found = []
    if not (np.array_equal(path[0], scenario.start_enu_m) and np.array_equal(path[-1], scenario.goal_enu_m)):
        found.append("end points")
    if np.any(path < np.asarray(scenario.bounds.min_enu_m) - 1e-9) or np.any(
        path > np.asarray(scenario.bounds.max_enu_m) + 1e-9
    ):
        found.append("bounds")
    if scenario.obstacles:
        clearance = (field or ObstacleField(scenario.obstacles)).polyline_clearance(path)
        # fcl's GJK is within ~3e-5 m on cylinders
        if clearance < scenario.vehicle.r_safe_m - 1e-4:
            found.append(f"fcl clearance {clearance:.3f} m")
    turns = turns_deg(path)
    if len(turns) and float(np.max(turns)) > scenario.vehicle.max_turn_deg + 1e-6:
        found.append(f"turn {float(np.max(turns)):.2f} deg")
    pitch = _pitch_deg(path)
    if len(pitch) and float(np.max(pitch)) > scenario.vehicle.max_pitch_deg + 1e-6:
        found.append(f"pitch {float(np.max(pitch)):.2f} deg")
    return found


def flight_problems(scenario: Scenario, result: PlanResult) -> list[str]:
    """``path_problems`` of a plan's path (``["no path"]`` without one)."""
    if len(result.path_enu_m) == 0:
        return ["no path"]
    return path_problems(scenario, np.asarray(result.path_enu_m, dtype=np.float64))


def reference_finds(scenario: Scenario) -> bool:
    """The reference search with the limits finds a flyable path on one of the pipeline's lattices."""
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    for fraction, offset in LATTICES:
        checker = CollisionChecker(
            build_world(scenario, node_offset=offset, resolution_m=scenario.resolution_m * fraction)
        )
        found = turn_search(checker, start, goal, scenario.vehicle.max_turn_deg)
        if len(found.path_enu_m) and not path_problems(scenario, found.path_enu_m):
            return True
        if math.isfinite(found.cost_m):
            return False
    return False
