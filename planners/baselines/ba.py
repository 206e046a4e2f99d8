"""The bat algorithm: Yang X.-S., "A new metaheuristic bat-inspired algorithm", NICSO 2010, SCI 284, pp. 65-74.

    f_i = f_min + (f_max - f_min) beta,  v_i <- v_i + (x_i - x*) f_i,  x_new = x_i + v_i

with beta ~ U(0, 1); where a draw exceeds the bat's pulse rate r_i, the candidate is a local walk around the
best instead, ``x_new = x* + eps mean(A) s`` (eps ~ U[-1, 1] per dimension, ``s = walk`` times the range [R]).
The candidate replaces the bat when it is no worse and a draw is below the bat's loudness A_i; then
``A_i <- alpha A_i`` and ``r_i <- r0 (1 - exp(-gamma t))``. The best is updated from every candidate.

Parameters: f in [0, 2], A0 = 1, r0 = 0.5, alpha = gamma = 0.9, 40 bats (the harness note, B6). Choice [R]: the
bats move synchronously (one vectorised update per iteration) where Yang's code updates the best bat by bat;
positions are clipped to the box. Library versions depart from Yang (mealpy ``OriginalBA`` moves with the old
velocity and keeps A, r constant; niapy inverts the pulse-rate test), so none is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.baselines.budget import Budget
from planners.baselines.params import check_fraction, check_int, check_positive
from planners.baselines.waypoints import Array

__all__ = ["BAParams", "ba"]


@dataclass(frozen=True, kw_only=True)
class BAParams:
    """Bat algorithm parameters (see the module docstring)."""

    pop: int = 40
    f_min: float = 0.0
    f_max: float = 2.0
    loudness: float = 1.0
    pulse_rate: float = 0.5
    alpha: float = 0.9
    gamma: float = 0.9
    walk: float = 0.01

    def __post_init__(self) -> None:
        check_int("pop", self.pop, 2)
        check_positive("f_min", self.f_min, allow_zero=True)
        check_positive("f_max", self.f_max)
        if self.f_max < self.f_min:
            raise ValueError(f"f_max: must be >= f_min ({self.f_min}), got {self.f_max!r}")
        for name in ("loudness", "pulse_rate", "alpha", "walk"):
            check_fraction(name, getattr(self, name))
        check_positive("gamma", self.gamma)


def ba(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: BAParams
) -> None:
    """Minimise ``budget``'s objective over the box until the budget is spent."""
    N, D = p.pop, lower.size
    step = p.walk * (upper - lower)
    x = init[0] + rng.random((N, D)) * (init[1] - init[0])
    v = np.zeros((N, D))
    f = budget(x)
    best_i = int(np.argmin(f))
    best, best_f = x[best_i].copy(), float(f[best_i])
    loud = np.full(N, p.loudness)
    rate = np.full(N, p.pulse_rate)
    t = 0
    while not budget.exhausted:
        t += 1
        freq = p.f_min + (p.f_max - p.f_min) * rng.random((N, 1))
        v = v + (x - best) * freq
        cand = x + v
        walking = rng.random(N) > rate
        eps = rng.uniform(-1, 1, (int(walking.sum()), D))
        cand[walking] = best + eps * float(loud.mean()) * step
        cand = np.clip(cand, lower, upper)
        fc = budget(cand)
        accept = (fc <= f) & (rng.random(N) < loud)
        x[accept], f[accept] = cand[accept], fc[accept]
        loud[accept] *= p.alpha
        rate[accept] = p.pulse_rate * (1.0 - math.exp(-p.gamma * t))
        i = int(np.argmin(fc))
        if fc[i] <= best_f:
            best, best_f = cand[i].copy(), float(fc[i])
