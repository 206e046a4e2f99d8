"""Re-planning for the APF avoider: the global planner again, from where the vehicle will be, around the tracks
that block the way (as inflated static spheres).

``replan(scenario, request)`` runs ``planners.plan`` on the scenario with the request's start and the spheres
added to the static obstacles (moving obstacles dropped), and returns the new flyable path only when the plan is
``exact`` (or breaks only ``max_turn_deg``: the avoider slows for sharp corners); anything else is ``None`` (the
avoider then holds and retries). Pure and deterministic.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.apf import ReplanRequest
from planners.apf_kernels import nearest_static
from planners.geometry import pack_obstacles
from planners.pipeline import PlanStatus, plan
from planners.scenario import Scenario, Sphere
from planners.world_kernels import min_segment_clearance

__all__ = ["replan"]

Vec = npt.NDArray[np.float64]


def _problem(
    scenario: Scenario, start: npt.NDArray[np.float64], goal: npt.NDArray[np.float64], spheres: Any
) -> Scenario:
    extra = tuple(Sphere(center_enu_m=(float(c[0]), float(c[1]), float(c[2])), radius_m=float(c[3])) for c in spheres)
    return replace(
        scenario,
        start_enu_m=(float(start[0]), float(start[1]), float(start[2])),
        goal_enu_m=(float(goal[0]), float(goal[1]), float(goal[2])),
        obstacles=scenario.obstacles + extra,
        dynamic_obstacles=(),
    )


def _clearance(kinds: Any, params: Any, point: npt.NDArray[np.float64]) -> tuple[float, npt.NDArray[np.float64]]:
    d, qx, qy, qz = nearest_static(float(point[0]), float(point[1]), float(point[2]), kinds, params)
    return d, np.array([qx, qy, qz])


def _clear_start(scenario: Scenario, start: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Move a start that lies a little inside ``r_safe`` of the static obstacles (the avoider may fly at
    ``r_safe - static_tolerance``) out to ``r_safe`` + 5 mm: pushed straight out of the nearest obstacle, again
    while another is then too close (a narrow gap: the pushes settle in its middle), else the nearest such point
    of a 1 cm grid within 0.3 m."""
    kinds, params, _ = pack_obstacles(scenario.obstacles)
    need = scenario.vehicle.r_safe_m + 0.005
    point = np.asarray(start, dtype=np.float64)
    d, _ = _clearance(kinds, params, point)
    if not (0.0 < d < need):
        return point
    for _ in range(30):
        d, q = _clearance(kinds, params, point)
        if d >= need or d <= 0.0:
            break
        point = point + (point - q) / d * (need - d + 1e-4)
    if _clearance(kinds, params, point)[0] >= need and float(np.linalg.norm(point - start)) <= 0.3:
        return point
    axis = np.arange(-0.3, 0.3001, 0.01)
    offsets = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = offsets[np.argsort(np.linalg.norm(offsets, axis=1), kind="stable")]
    for offset in offsets:
        candidate = start + offset
        if _clearance(kinds, params, candidate)[0] >= need:
            return np.asarray(candidate, dtype=np.float64)
    return np.asarray(start, dtype=np.float64)


def replan(scenario: Scenario, request: ReplanRequest, planner: str = "msf-mtpo") -> npt.NDArray[np.float64] | None:
    """The new path from ``request.start_enu_m`` to the goal, or ``None`` when no exact plan exists.

    With ``request.clearance_m`` > 0 the blocking tracks' inflated spheres are first avoided with ``r_safe``
    widened by it (the start pushed out to the wider clearance first): a path that keeps ``r_safe`` exactly leaves
    the shield's static rollouts no room for the vehicle's tracking error, and it steps in, braking, again and
    again along it. Then, at ``r_safe``, the blocking tracks as the request's inflated spheres; when that leaves no
    way (an inflated sphere can close a corridor), as spheres of their own radius plus uncertainty only
    (``request.core_spheres``); when that fails too, the path is planned in the static world alone; when even
    that fails (a pocket the planner's lattice cannot leave), the rest of the current path. A start a
    little inside ``r_safe`` of a static obstacle is moved out first; the path then begins with the short
    segment from the vehicle to that point."""
    given = np.asarray(request.start_enu_m, dtype=np.float64)
    goal = np.asarray(request.goal_enu_m, dtype=np.float64)
    if request.clearance_m > 0.0:
        margin = scenario.vehicle.safety_margin_m + request.clearance_m
        wider = replace(scenario, vehicle=replace(scenario.vehicle, safety_margin_m=margin))
        moved = _clear_start(wider, given)
        if _way_out(scenario, given, moved):
            path, _ = _attempt(wider, moved, given, goal, request.spheres, planner)
            if path is not None and _not_a_detour(path, given, request.resume_enu_m):
                return path
    start = _clear_start(scenario, given)
    # the inflated spheres, then the tracks' own size, then the static world alone (the field avoids the tracks
    # on that path, which is better than holding while they move)
    for spheres in (request.spheres, request.core_spheres, np.zeros((0, 4))):
        path, status = _attempt(scenario, start, given, goal, spheres, planner)
        if path is not None:
            return path
        if status is PlanStatus.INVALID_GOAL or (status is PlanStatus.INVALID_START and not len(spheres)):
            break
    return _resume(scenario, request)


_DETOUR_RATIO = 1.15  # a wider path longer than this times the current way to the goal (plus 1 m) is another route
_DETOUR_SLACK_M = 1.0


def _length(path: Vec) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0


def _not_a_detour(path: Vec, given: Vec, rest: Vec) -> bool:
    """Whether ``path`` is about as long as the way the vehicle was flying (``rest``, from ``given``): widening
    the clearance by a few centimetres must not buy a different route (a climb over the clutter, a way round a
    block: longer, and slower than the shield's interventions it saves)."""
    rest = np.asarray(rest, dtype=np.float64).reshape(-1, 3)
    if len(rest) == 0:
        return True
    way = float(np.linalg.norm(rest[0] - given)) + _length(rest)
    return _length(path) <= _DETOUR_RATIO * way + _DETOUR_SLACK_M


def _way_out(scenario: Scenario, given: Vec, moved: Vec) -> bool:
    """Whether the straight way from ``given`` to ``moved`` comes no nearer to the static obstacles than ``given``
    is (or than ``r_safe``)."""
    if float(np.linalg.norm(moved - given)) <= 1e-9:
        return True
    kinds, params, aabbs = pack_obstacles(scenario.obstacles)
    if not kinds.size:
        return True
    here = _clearance(kinds, params, given)[0]
    way = min_segment_clearance(np.ascontiguousarray([given, moved], dtype=np.float64), kinds, params, aabbs)[0]
    return bool(way >= min(here, scenario.vehicle.r_safe_m) - 1e-3)


def _attempt(
    scenario: Scenario, start: Vec, given: Vec, goal: Vec, spheres: Any, planner: str
) -> tuple[Vec | None, PlanStatus | None]:
    """One plan from ``start`` (``given`` moved out of the obstacles) around ``spheres``: the path (from ``given``)
    when it is flyable, and the plan's status."""
    try:
        result = plan(_problem(scenario, start, goal, spheres), planner)
    except ArithmeticError:  # a degenerate corner in the planner's smoothing: try the next, simpler problem
        return None, None
    # A corner sharper than max_turn_deg is flyable for the avoider (its speed schedule slows for it); a
    # clearance, bounds or climb violation is not.
    turns_only = result.status is PlanStatus.INFEASIBLE and all(v.startswith("turn") for v in result.violations)
    if not (result.status is PlanStatus.EXACT or turns_only):
        return None, result.status
    path = np.asarray(result.path_enu_m, dtype=np.float64)
    if float(np.linalg.norm(start - given)) > 1e-9:
        path = np.vstack([given, path])
    return path, result.status


def _resume(scenario: Scenario, request: ReplanRequest) -> npt.NDArray[np.float64] | None:
    """The last resort: back to the rest of the current path (it was flown to here), when the way back to it
    keeps ``r_safe`` less 5 cm (the avoider's static tolerance) from the static obstacles."""
    rest = np.asarray(request.resume_enu_m, dtype=np.float64)
    if len(rest) < 2:
        return None
    start = np.asarray(request.start_enu_m, dtype=np.float64)
    kinds, params, aabbs = pack_obstacles(scenario.obstacles)
    if kinds.size:
        back = np.ascontiguousarray([start, rest[0]], dtype=np.float64)
        if min_segment_clearance(back, kinds, params, aabbs)[0] < scenario.vehicle.r_safe_m - 0.05:
            return None
    return np.vstack([start, rest]) if float(np.linalg.norm(rest[0] - start)) > 1e-6 else rest
