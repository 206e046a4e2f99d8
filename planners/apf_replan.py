"""Re-planning for the APF avoider: the global planner again, from where the vehicle will be, around the tracks
that block the way (as inflated static spheres).

``replan(scenario, request)`` runs ``planners.plan`` on the scenario with the request's start and the spheres
added to the static obstacles (moving obstacles dropped), and returns the new flyable path only when the plan is
``exact``; anything else is ``None`` (the avoider then holds and retries). Pure and deterministic.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from planners.apf import ReplanRequest
from planners.pipeline import PlanStatus, plan
from planners.scenario import Scenario, Sphere

__all__ = ["replan"]


def replan(scenario: Scenario, request: ReplanRequest, planner: str = "msf-mtpo") -> npt.NDArray[np.float64] | None:
    """The new path from ``request.start_enu_m`` to the goal, or ``None`` when no exact plan exists."""
    spheres = tuple(
        Sphere(center_enu_m=(float(s[0]), float(s[1]), float(s[2])), radius_m=float(s[3])) for s in request.spheres
    )
    start = request.start_enu_m
    problem = replace(
        scenario,
        start_enu_m=(float(start[0]), float(start[1]), float(start[2])),
        goal_enu_m=tuple(float(v) for v in request.goal_enu_m),  # type: ignore[arg-type]
        obstacles=scenario.obstacles + spheres,
        dynamic_obstacles=(),
    )
    result = plan(problem, planner)
    if result.status is not PlanStatus.EXACT:
        return None
    return np.asarray(result.path_enu_m, dtype=np.float64)
