"""Improved A*: the stand-in for the paper's ref. 25 ("Li et al.", title not recoverable), which "integrates the
dynamics and control characteristics of quadrotor UAVs, designing a new heuristic evaluation function and
obstacle penalty mechanism". Similar published recipes: "Research on 3D Path Planning of Quadrotor Based on
Improved A*" (Processes 11(2):334, 2023) and "The Improved A* Algorithm for Quadrotor UAVs under Forest Obstacle
Avoidance" (Appl. Sci. 13(7):4290, 2023).

Stand-in [R] (the harness note, B2), on the project's 26-move grid with exact capsule-checked moves:

- dynamic heuristic weight ``f = g + w h``, ``w = 1 + eps h / h(S)`` (eps = 0.5): greedy far from the goal,
  admissible near it;
- obstacle-proximity penalty ``L (1 + beta phi(d))``, ``phi(d) = max(0, 1 - (d - r_safe) / d_p)``, beta = 1,
  d_p = 1.5 m, d the exact clearance of the move's end node;
- turn penalty ``gamma (theta / pi) L`` against the parent move (gamma = 0.5), and the vehicle's turn limit as a
  hard constraint (the pitch limit is in the move set, as for every grid search here);
- output: the raw grid polyline, as the paper would have shown it.

Deterministic (no seed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planners.baselines.astar_improved_kernel import improved_astar_kernel
from planners.baselines.common import Baseline, BaselinePath, split_params
from planners.baselines.params import check_int, check_positive
from planners.neighbourhood import move_set
from planners.scenario import Scenario
from planners.search import SearchOutcome, _links, _node_positions
from planners.world import CollisionChecker, pitch_ok
from planners.world_kernels import clearance_field

__all__ = ["IMPROVED_ASTAR", "ImprovedAStarParams"]


@dataclass(frozen=True, kw_only=True)
class ImprovedAStarParams:
    """Weights of the improved A* cost (see the module docstring)."""

    eps: float = 0.5
    beta: float = 1.0
    d_p: float = 1.5
    gamma: float = 0.5
    max_expansions: int = 50_000_000

    def __post_init__(self) -> None:
        for name in ("eps", "beta", "gamma"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_positive("d_p", self.d_p)
        check_int("max_expansions", self.max_expansions, 1)


def _run(scenario: Scenario, checker: CollisionChecker, params: Mapping[str, Any]) -> BaselinePath:
    (p,) = split_params(params, ImprovedAStarParams)
    w = checker.world
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    moves = move_set(26, w.max_pitch_deg)
    move_len = np.linalg.norm(moves, axis=1) * w.resolution_m
    near = clearance_field(w.origin_m, w.resolution_m, w.shape, w.kinds, w.params, w.aabbs, w.r_safe_m + p.d_p)
    n_grid = int(np.prod(w.shape))
    start_nodes, start_cost = _links(checker, start, moves)
    goal_nodes, goal_cost = _links(checker, goal, moves)
    goal_link = np.full(n_grid, math.inf)
    goal_link[goal_nodes] = goal_cost
    direct_ok = pitch_ok(start, goal, w.tan_pitch) and checker.segment_free(start, goal)
    grid = (w.shape, moves, move_len, w.origin_m, w.resolution_m, w.clearance_m, near)
    links = (start_nodes, start_cost, goal_link, float(np.linalg.norm(goal - start)) if direct_ok else math.inf)
    weights = (float(p.eps), float(p.beta), float(p.d_p), float(p.gamma))
    status, nodes, expansions = improved_astar_kernel(
        grid, links, checker.geo(), w.r_safe_m, start, goal, weights,
        math.radians(scenario.vehicle.max_turn_deg), np.int64(p.max_expansions),
    )  # fmt: skip
    outcome = SearchOutcome(int(status))
    if outcome is not SearchOutcome.FOUND:
        return BaselinePath.failed(outcome, int(expansions))
    path = _node_positions(checker, nodes, start, goal)
    return BaselinePath(
        outcome=outcome, path_enu_m=path, waypoints_enu_m=path, stages={"search": path}, work=int(expansions)
    )


IMPROVED_ASTAR = Baseline(
    summary="improved A*: dynamic heuristic weight, obstacle and turn penalties, turn limit; raw grid path",
    stochastic=False,
    run=_run,
    validate=lambda params: split_params(params, ImprovedAStarParams),
)
