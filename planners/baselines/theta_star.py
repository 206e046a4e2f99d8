"""Theta* and Lazy Theta* in 3-D: any-angle grid search with the project's exact line of sight (a peer, not one
of the paper's baselines: the standard "few turns, near-shortest" grid planner, and so the honest rival of
MSF-MTPO's claim).

References: Nash, Daniel, Koenig & Felner, "Theta*: Any-Angle Path Planning on Grids", AAAI 2007; Nash, Koenig
& Tovey, "Lazy Theta*: Any-Angle Path Planning and Path Length Analysis in 3D", AAAI 2010.

On the 26-move grid of ``planners.search`` (nodes at cell centres, exact start and goal joined by checked links).
Line of sight is the exact capsule test plus the pitch limit (``prune_kernel.visible``), never a voxel
approximation. Output: the any-angle polyline, raw (no smoothing), so the turn limit is not enforced and the end
check reports a sharper turn as infeasible. Deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planners.baselines.common import Baseline, BaselinePath, split_params
from planners.baselines.params import check_int
from planners.baselines.theta_star_kernel import theta_star_kernel
from planners.neighbourhood import move_set
from planners.scenario import Scenario
from planners.search import SearchOutcome, _links, _node_positions
from planners.world import CollisionChecker, pitch_ok

__all__ = ["ThetaStarParams", "theta_star_baseline"]


@dataclass(frozen=True, kw_only=True)
class ThetaStarParams:
    """Expansion budget of the search."""

    max_expansions: int = 50_000_000

    def __post_init__(self) -> None:
        check_int("max_expansions", self.max_expansions, 1)


def theta_star_baseline(lazy: bool) -> Baseline:
    """The registry entry of Theta* (``lazy=False``) or Lazy Theta*."""

    def run(scenario: Scenario, checker: CollisionChecker, params: Mapping[str, Any]) -> BaselinePath:
        (p,) = split_params(params, ThetaStarParams)
        w = checker.world
        start = np.asarray(scenario.start_enu_m, dtype=np.float64)
        goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
        moves = move_set(26, w.max_pitch_deg)
        n_grid = int(np.prod(w.shape))
        start_nodes, _ = _links(checker, start, moves)
        goal_nodes, goal_cost = _links(checker, goal, moves)
        goal_link = np.full(n_grid, math.inf)
        goal_link[goal_nodes] = goal_cost
        linked = np.zeros(n_grid, dtype=np.uint8)
        linked[start_nodes] = 1
        direct_ok = pitch_ok(start, goal, w.tan_pitch) and checker.segment_free(start, goal)
        tan_pitch = w.tan_pitch if math.isfinite(w.tan_pitch) else 1e300
        status, nodes, expansions = theta_star_kernel(
            (w.shape, moves, w.origin_m, w.resolution_m, w.clearance_m),
            (start_nodes, linked, goal_link, direct_ok),
            checker.geo(), w.r_safe_m, tan_pitch, start, goal, lazy, np.int64(p.max_expansions),
        )  # fmt: skip
        outcome = SearchOutcome(int(status))
        if outcome is not SearchOutcome.FOUND:
            return BaselinePath.failed(outcome, int(expansions))
        path = _node_positions(checker, nodes, start, goal)
        return BaselinePath(
            outcome=outcome, path_enu_m=path, waypoints_enu_m=path, stages={"search": path}, work=int(expansions)
        )

    return Baseline(
        summary=("Lazy Theta*" if lazy else "Theta*") + " (3-D, exact line of sight), raw any-angle path",
        stochastic=False,
        run=run,
        validate=lambda params: split_params(params, ThetaStarParams),
    )
