"""Improved RRT: the stand-in for the paper's ref. 51 (never described in the text), built from the usual
quadrotor RRT improvements (goal bias, attraction-guided steering, clearance-adaptive step, direct goal
connection; cf. TD-RRT*, World Electr. Veh. J. 15(1):29, 2024). LaValle, "Rapidly-exploring random trees",
TR 98-11 (1998) for the base.

Each iteration [R, the harness note B3]: ``q_rand = G`` with probability ``goal_bias`` (0.1), otherwise uniform in
the bounds; ``q_near`` is the nearest tree node (brute force); the step direction is
``unit(unit(q_rand - q_near) + k_g unit(G - q_near))`` (k_g = 0.5); the step length is
``clip(step (1 + c(q_near) / r_safe) / 2, step_min, step_max)`` (1 m, 0.5 m, 2 m) with c the exact clearance, never
past q_rand. The new node is kept when the motion passes the exact checker (bounds, pitch, capsule) and, [R] so
that the tree respects the vehicle, when its heading change at q_near is within the turn limit. Whenever G is
within ``connect_m`` (5 m) of a new node, in line of sight and within the turn limit, the search stops. It
gives up after ``samples`` iterations (2e4) or ``time_limit_s`` (5 s).

Two registered rows: ``rrt-improved`` is the raw tree path (every tree node a vertex, as the paper's numbers
imply it was reported); ``rrt-improved-los`` applies the paper's own greedy shortcutting
(``inflection.prune_path`` with ``method="greedy"``) to it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planners.baselines.common import Baseline, BaselinePath, make_rng, split_params
from planners.baselines.params import check_fraction, check_int, check_positive
from planners.inflection import PruneParams, prune_path
from planners.scenario import Scenario
from planners.search import SearchOutcome
from planners.world import CollisionChecker, Points3

__all__ = ["RRTParams", "rrt_baseline"]


@dataclass(frozen=True, kw_only=True)
class RRTParams:
    """Improved RRT parameters (see the module docstring)."""

    seed: int = 0
    goal_bias: float = 0.1
    attraction: float = 0.5
    step_m: float = 1.0
    step_min_m: float = 0.5
    step_max_m: float = 2.0
    connect_m: float = 5.0
    samples: int = 20_000
    time_limit_s: float = 5.0

    def __post_init__(self) -> None:
        check_int("seed", self.seed, 0)
        check_int("samples", self.samples, 1)
        check_fraction("goal_bias", self.goal_bias)
        for name in ("attraction",):
            check_positive(name, getattr(self, name), allow_zero=True)
        for name in ("step_m", "step_min_m", "step_max_m", "connect_m", "time_limit_s"):
            check_positive(name, getattr(self, name))
        if self.step_max_m < self.step_min_m:
            raise ValueError(f"step_max_m: must be >= step_min_m ({self.step_min_m}), got {self.step_max_m!r}")


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros(3)


def _turn_ok(parent: np.ndarray | None, node: np.ndarray, new: np.ndarray, cos_limit: float) -> bool:
    if parent is None:
        return True
    a, b = node - parent, new - node
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    return na < 1e-12 or nb < 1e-12 or float(a @ b) >= cos_limit * na * nb - 1e-12


def grow_tree(scenario: Scenario, checker: CollisionChecker, p: RRTParams, name: str) -> tuple[Points3 | None, int]:
    """The raw tree path from the start to the goal, or ``None``, and the samples drawn."""
    rng = make_rng(name, p.seed)
    w = checker.world
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    cos_limit = math.cos(math.radians(min(scenario.vehicle.max_turn_deg, 180.0)))
    nodes = np.empty((p.samples + 2, 3))
    parent = np.full(p.samples + 2, -1, dtype=np.int64)
    clear = np.empty(p.samples + 2)
    nodes[0], clear[0], n = start, checker.clearance(start), 1
    started = time.perf_counter()
    to_goal = goal - start
    if float(np.linalg.norm(to_goal)) <= p.connect_m and checker.check_motion(start, goal):
        return np.vstack([start, goal]), 0
    for sample in range(1, p.samples + 1):
        if time.perf_counter() - started > p.time_limit_s:
            return None, sample - 1
        q_rand = goal if rng.random() < p.goal_bias else w.lower_m + rng.random(3) * (w.upper_m - w.lower_m)
        near = int(np.argmin(np.sum((nodes[:n] - q_rand) ** 2, axis=1)))
        q_near = nodes[near]
        direction = _unit(_unit(q_rand - q_near) + p.attraction * _unit(goal - q_near))
        step = min(max(p.step_m * (1 + clear[near] / w.r_safe_m) / 2, p.step_min_m), p.step_max_m)
        step = min(step, float(np.linalg.norm(q_rand - q_near)))
        if step <= 1e-9 or not direction.any():
            continue
        q_new = q_near + step * direction
        grand = nodes[parent[near]] if parent[near] >= 0 else None
        if not (checker.check_motion(q_near, q_new) and _turn_ok(grand, q_near, q_new, cos_limit)):
            continue
        nodes[n], parent[n], clear[n] = q_new, near, checker.clearance(q_new)
        n += 1
        if (
            float(np.linalg.norm(goal - q_new)) <= p.connect_m
            and _turn_ok(q_near, q_new, goal, cos_limit)
            and checker.check_motion(q_new, goal)
        ):
            chain = [goal]
            v = n - 1
            while v >= 0:
                chain.append(nodes[v])
                v = int(parent[v])
            return np.asarray(chain[::-1]), sample
    return None, p.samples


def rrt_baseline(name: str, shortcut: bool) -> Baseline:
    """The registry entry: the raw tree path, or the tree path after the paper's greedy shortcutting."""

    def run(scenario: Scenario, checker: CollisionChecker, params: Mapping[str, Any]) -> BaselinePath:
        (p,) = split_params(params, RRTParams)
        raw, samples = grow_tree(scenario, checker, p, name)
        if raw is None:
            return BaselinePath.failed(SearchOutcome.BUDGET_EXHAUSTED, samples)
        if not shortcut:
            return BaselinePath(
                outcome=SearchOutcome.FOUND, path_enu_m=raw, waypoints_enu_m=raw, stages={"search": raw}, work=samples
            )
        pruned = prune_path(raw, checker, PruneParams(method="greedy", candidates="all"))
        return BaselinePath(
            outcome=SearchOutcome.FOUND,
            path_enu_m=pruned,
            waypoints_enu_m=pruned,
            stages={"search": raw, "pruned": pruned},
            work=samples,
        )

    summary = "improved RRT (goal bias, attraction, adaptive step)" + (
        " + the paper's greedy shortcutting" if shortcut else ", raw tree path"
    )
    return Baseline(summary=summary, stochastic=True, run=run, validate=lambda params: split_params(params, RRTParams))
