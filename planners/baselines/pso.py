"""Particle swarm optimisation (Kennedy & Eberhart 1995; inertia weight of Shi & Eberhart 1998), global best.

    v <- w v + c1 r1 (p - x) + c2 r2 (g - x),   |v| <= v_max,   x <- clip(x + v)

with r1, r2 ~ U(0, 1) per dimension, p each particle's best and g the swarm's best. Two inertia schedules:
linear from ``w_start`` to ``w_end`` over the budget (the "standard PSO" of the harness note: 0.9 -> 0.4,
c1 = c2 = 2, v_max = 0.2 of the range), and a multiplicative damping per iteration (SPSO, Phung & Ha 2021:
w = 1 damped by 0.98, c1 = c2 = 1.5, v_max = 0.5 of the range). ``mirror`` is SPSO's velocity mirroring: where
a particle leaves the range its velocity component is negated before the position is clipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.baselines.budget import Budget
from planners.baselines.params import check_fraction, check_int, check_positive
from planners.baselines.waypoints import Array

__all__ = ["PSOParams", "pso"]


@dataclass(frozen=True, kw_only=True)
class PSOParams:
    """PSO parameters (see the module docstring); ``v_max`` is a fraction of each variable's range."""

    pop: int = 50
    w_start: float = 0.9
    w_end: float = 0.4
    w_damping: float = 1.0
    c1: float = 2.0
    c2: float = 2.0
    v_max: float = 0.2
    mirror: bool = False

    def __post_init__(self) -> None:
        check_int("pop", self.pop, 2)
        for name in ("w_start", "w_end", "c1", "c2"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_fraction("w_damping", self.w_damping)
        check_fraction("v_max", self.v_max)
        if not isinstance(self.mirror, bool):
            raise ValueError(f"mirror: must be true or false, got {self.mirror!r}")


def pso(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: PSOParams
) -> None:
    """Minimise ``budget``'s objective over the box until the budget is spent (the best is kept by ``budget``)."""
    N, D = p.pop, lower.size
    v_max = p.v_max * (upper - lower)
    x = init[0] + rng.random((N, D)) * (init[1] - init[0])
    v = np.zeros((N, D))
    f = budget(x)
    best_x, best_f = x.copy(), f.copy()
    iteration = 0
    while not budget.exhausted:
        g = best_x[int(np.argmin(best_f))]
        w = (p.w_start + (p.w_end - p.w_start) * budget.progress) * p.w_damping**iteration
        r1, r2 = rng.random((N, D)), rng.random((N, D))
        v = np.clip(w * v + p.c1 * r1 * (best_x - x) + p.c2 * r2 * (g - x), -v_max, v_max)
        moved = x + v
        if p.mirror:
            v = np.where((moved < lower) | (moved > upper), -v, v)
        x = np.clip(moved, lower, upper)
        f = budget(x)
        better = f < best_f
        best_x[better], best_f[better] = x[better], f[better]
        iteration += 1
