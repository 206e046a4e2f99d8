"""IWOA, the improved multi-strategy fusion whale algorithm: You D., Kang S., Yu J., Wen C., "Path Planning of
Robot Based on Improved Multi-Strategy Fusion Whale Algorithm", Electronics 13(17), 3443 (2024),
doi:10.3390/electronics13173443 (the paper's ref. 36; a 2-D warehouse-robot planner the paper uses in 3-D).

Base: the whale optimisation algorithm (Mirjalili & Lewis 2016): ``a = 2 - 2t/T``, ``A = 2 a r - a``,
``C = 2 r`` (one draw per whale); with p < 0.5 a whale encircles the best, ``x* - A |C x* - x|``, when
``|A| < 1`` and searches around a random whale otherwise; with p >= 0.5 it spirals,
``|x* - x| e^(b l) cos(2 pi l) + x*`` (b = 1, l ~ U[-1, 1]). No greedy selection.

The IWOA changes (names from the source; formulas [R], the source's not retrieved):

1. improved Tent map initialisation, ``c <- (2c + r/N) mod 1`` if ``c < 0.5`` else ``(2(1 - c) + r/N) mod 1``;
2. differentiated dynamic weights: the encircling and search steps are scaled by
   ``w1 = 0.5 + 0.5 cos(pi t/T)`` and the spiral step by ``w2 = 0.5 + 0.5 cos(pi t / 2T)``. The weights scale
   the steps, not the leader: a weight on x* itself pulls every whale towards the coordinate origin;
3. sine-cosine threshold switching to golden-sine updates (Tanyildizi & Demir 2017): when a draw exceeds
   ``P(t) = 0.5 (1 + cos(pi t/T))`` the whale takes ``x |sin r1| - r2 sin r1 |x1 x* - x2 x|`` (r1 ~ U[0, 2 pi],
   r2 ~ U[0, pi] per dimension, x1 = -pi + (1 - tau) 2 pi, x2 = -pi + tau 2 pi, tau the golden ratio - 1);
4. the source's hierarchical length-then-smoothness fitness is replaced by the shared objective.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.baselines.budget import Budget
from planners.baselines.params import check_int, check_positive
from planners.baselines.waypoints import Array

__all__ = ["IWOAParams", "improved_tent", "iwoa"]

_TAU = (math.sqrt(5.0) - 1.0) / 2.0
_X1 = -math.pi + (1.0 - _TAU) * 2.0 * math.pi
_X2 = -math.pi + _TAU * 2.0 * math.pi


@dataclass(frozen=True, kw_only=True)
class IWOAParams:
    """IWOA parameters: population and the spiral constant b."""

    pop: int = 50
    spiral_b: float = 1.0

    def __post_init__(self) -> None:
        check_int("pop", self.pop, 2)
        check_positive("spiral_b", self.spiral_b)


def improved_tent(rng: np.random.Generator, n: int, d: int) -> Array:
    """``(n, d)`` points of the improved Tent map in [0, 1), one random seed per dimension."""
    c = rng.random(d)
    out = np.empty((n, d))
    for i in range(n):
        out[i] = c
        kick = rng.random(d) / n
        c = np.where(c < 0.5, (2 * c + kick) % 1.0, (2 * (1 - c) + kick) % 1.0)
    return out


def iwoa(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: IWOAParams
) -> None:
    """Minimise ``budget``'s objective over the box until the budget is spent."""
    N, D = p.pop, lower.size
    x = init[0] + improved_tent(rng, N, D) * (init[1] - init[0])
    f = budget(x)
    best_i = int(np.argmin(f))
    best, best_f = x[best_i].copy(), float(f[best_i])
    while not budget.exhausted:
        tau = budget.progress
        a = 2.0 - 2.0 * tau
        w1 = 0.5 + 0.5 * math.cos(math.pi * tau)
        w2 = 0.5 + 0.5 * math.cos(math.pi * tau / 2)
        A = (2 * a * rng.random(N) - a)[:, None]
        C = (2 * rng.random(N))[:, None]
        chance = rng.random(N)
        ell = rng.uniform(-1, 1, (N, 1))
        partner = x[rng.integers(0, N, N)]
        leader = np.where((np.abs(A) < 1), best, partner)
        swim = leader - w1 * A * np.abs(C * leader - x)
        spiral = best + w2 * np.abs(best - x) * np.exp(p.spiral_b * ell) * np.cos(2 * math.pi * ell)
        moved = np.where((chance < 0.5)[:, None], swim, spiral)
        golden = rng.random(N) > 0.5 * (1 + math.cos(math.pi * tau))
        if golden.any():
            k = int(golden.sum())
            r1 = rng.uniform(0, 2 * math.pi, (k, D))
            r2 = rng.uniform(0, math.pi, (k, D))
            xg = x[golden]
            moved[golden] = xg * np.abs(np.sin(r1)) - r2 * np.sin(r1) * np.abs(_X1 * best - _X2 * xg)
        x = np.clip(moved, lower, upper)
        f = budget(x)
        i = int(np.argmin(f))
        if f[i] < best_f:
            best, best_f = x[i].copy(), float(f[i])
