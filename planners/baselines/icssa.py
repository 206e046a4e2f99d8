"""ICSSA, the improved chaos sparrow search algorithm: He Y., Wang M., "An improved chaos sparrow search algorithm
for UAV path planning", Sci. Rep. 14, 366 (2024), doi:10.1038/s41598-023-50484-8 (the paper's ref. 37).

Base: the sparrow search algorithm of Xue & Shen (Syst. Sci. Control Eng. 8(1):22-34, 2020), following the
structure of its authors' code: each sparrow keeps a memory (its best position); each iteration, sorted by
memory cost,

- producers (the best ``producers`` fraction, rank i): ``x = w(t) m exp(-i / (alpha T))`` when a draw
  ``R2 < safety`` (one draw per iteration), else ``x = m + Q`` (Q ~ N(0, 1), all dimensions);
- scroungers: the worse half starve, ``x = Q exp((m_worst - m) / i^2)``; the others follow the best producer
  x_P (see change 3);
- scouts (a random ``scouts`` fraction): ``x = m_best + beta |m - m_best|`` when worse than the best, else
  ``x = m + K |m - m_worst| / (f - f_worst + eps)`` (beta ~ N(0, 1) per dimension, K ~ U[-1, 1]);
- memories are replaced by better positions.

The four ICSSA changes (names from the source; formulas [R] where not retrieved):

1. piecewise linear chaotic map (PWLCM, p = 0.4) initialisation;
2. nonlinear dynamic producer weight ``w(t) = w_max - (w_max - w_min) (t/T)^2``, 0.9 -> 0.4;
3. sine-cosine scroungers (replacing the ``A+`` rule): ``x = m + r1 sin(r2) |r3 x_P - m|`` if ``r4 < 0.5``,
   else with ``cos``; ``r1 = 2 (1 - t/T)^1.5``, r2 ~ U[0, 2 pi], r3 ~ U[0, 2], r4 ~ U[0, 1] per dimension;
4. dynamic-boundary lens-imaging opposition of the best sparrow each iteration,
   ``x* = (a + b)/2 + (a + b)/(2k) - x/k`` with a, b the population's current per-dimension minimum and
   maximum and ``k = (1 + (t/T)^0.5)^10``, kept if better.

The producer rule multiplies coordinates, which pulls towards the coordinate origin (a corner of these maps);
it is kept literally, as in the source. ``T`` is the number of iterations the evaluation budget allows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.baselines.budget import Budget
from planners.baselines.params import check_fraction, check_int
from planners.baselines.waypoints import Array

__all__ = ["ICSSAParams", "icssa", "pwlcm"]


@dataclass(frozen=True, kw_only=True)
class ICSSAParams:
    """ICSSA parameters: PD, SD and ST of SSA, the PWLCM control parameter and the producer weight range."""

    pop: int = 50
    producers: float = 0.2
    scouts: float = 0.1
    safety: float = 0.8
    chaos_p: float = 0.4
    w_max: float = 0.9
    w_min: float = 0.4

    def __post_init__(self) -> None:
        check_int("pop", self.pop, 4)
        for name in ("producers", "scouts", "safety", "w_max", "w_min"):
            check_fraction(name, getattr(self, name))
        if not 0.0 < self.chaos_p < 0.5:
            raise ValueError(f"chaos_p: must be in (0, 0.5), got {self.chaos_p!r}")


def pwlcm(rng: np.random.Generator, n: int, d: int, p: float) -> Array:
    """``(n, d)`` points of the piecewise linear chaotic map in (0, 1), one random seed per dimension."""
    c = rng.uniform(0.01, 0.99, d)
    out = np.empty((n, d))
    for i in range(n):
        out[i] = c
        low = c < p
        mid = (c >= p) & (c < 0.5)
        high = (c >= 0.5) & (c < 1 - p)
        c = np.where(
            low, c / p, np.where(mid, (c - p) / (0.5 - p), np.where(high, (1 - p - c) / (0.5 - p), (1 - c) / p))
        )
        c = np.where((c <= 1e-12) | (c >= 1 - 1e-12), rng.uniform(0.01, 0.99, d), c)
    return out


def icssa(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: ICSSAParams
) -> None:
    """Minimise ``budget``'s objective over the box until the budget is spent."""
    N, D = p.pop, lower.size
    n_prod = max(1, round(p.producers * N))
    n_scout = max(1, round(p.scouts * N))
    T = max(budget.nfe / (N + n_scout + 1), 1.0)
    m = init[0] + pwlcm(rng, N, D, p.chaos_p) * (init[1] - init[0])
    mf = budget(m)
    while not budget.exhausted:
        tau = budget.progress
        order = np.argsort(mf, kind="stable")
        worst = m[order[-1]]
        f_worst = mf[order[-1]]
        x = m.copy()
        f = mf.copy()
        prod = order[:n_prod]
        rank = np.arange(1, n_prod + 1)[:, None]
        if rng.random() < p.safety:
            weight = p.w_max - (p.w_max - p.w_min) * tau**2
            alpha = 1.0 - rng.random((n_prod, 1))  # (0, 1]
            x[prod] = weight * m[prod] * np.exp(-rank / (alpha * T))
        else:
            x[prod] = m[prod] + rng.standard_normal((n_prod, 1))
        x[prod] = np.clip(x[prod], lower, upper)
        f[prod] = budget(x[prod])
        leader = x[prod][int(np.argmin(f[prod]))]
        scr = order[n_prod:]
        rank_s = np.arange(n_prod + 1, N + 1)
        starving = scr[rank_s > N / 2]
        following = scr[rank_s <= N / 2]
        if len(starving):
            i2 = (rank_s[rank_s > N / 2] ** 2)[:, None]
            x[starving] = rng.standard_normal((len(starving), 1)) * np.exp((worst - m[starving]) / i2)
        if len(following):
            k = len(following)
            r1 = 2.0 * (1.0 - tau) ** 1.5
            r2 = rng.uniform(0, 2 * math.pi, (k, D))
            r3 = rng.uniform(0, 2, (k, D))
            trig = np.where(rng.random((k, D)) < 0.5, np.sin(r2), np.cos(r2))
            x[following] = m[following] + r1 * trig * np.abs(r3 * leader - m[following])
        x[scr] = np.clip(x[scr], lower, upper)
        f[scr] = budget(x[scr])
        _scouts(budget, m, mf, x, f, rng, n_scout, worst, f_worst, lower, upper)
        better = f < mf
        m[better], mf[better] = x[better], f[better]
        _lens_opposition(budget, m, mf, lower, upper, tau)


def _scouts(
    budget: Budget, m: Array, mf: Array, x: Array, f: Array, rng: np.random.Generator, n: int,
    worst: Array, f_worst: float, lower: Array, upper: Array,
) -> None:  # fmt: skip
    """Aware sparrows: jump towards the best if worse than it, away from the worst if they are the best."""
    best = int(np.argmin(mf))
    picked = rng.permutation(len(m))[:n]
    beta = rng.standard_normal((n, m.shape[1]))
    K = rng.uniform(-1, 1, (n, 1))
    towards = m[best] + beta * np.abs(m[picked] - m[best])
    away = m[picked] + K * np.abs(m[picked] - worst) / (mf[picked] - f_worst - 1e-50)[:, None]
    moved = np.where((mf[picked] > mf[best])[:, None], towards, away)
    x[picked] = np.clip(np.nan_to_num(moved, nan=0.0, posinf=0.0, neginf=0.0), lower, upper)
    f[picked] = budget(x[picked])


def _lens_opposition(budget: Budget, m: Array, mf: Array, lower: Array, upper: Array, tau: float) -> None:
    """Dynamic-boundary lens-imaging opposition of the best memory, kept if better."""
    if budget.exhausted:
        return
    best = int(np.argmin(mf))
    a, b = m.min(axis=0), m.max(axis=0)
    k = (1.0 + math.sqrt(tau)) ** 10
    image = np.clip((a + b) / 2 + (a + b) / (2 * k) - m[best] / k, lower, upper)
    f_image = budget(image[None, :])[0]
    if f_image < mf[best]:
        m[best], mf[best] = image, f_image
