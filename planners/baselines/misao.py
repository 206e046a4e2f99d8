"""MISAO, the multi-strategy improved snow ablation optimiser: Zhou C., Li S., Xie C., Yuan P., Long X.,
"MISAO: A Multi-Strategy Improved Snow Ablation Optimizer for Unmanned Aerial Vehicle Path Planning",
Mathematics 12(18), 2870 (2024), doi:10.3390/math12182870 (the paper's ref. 38; no public code).

Base: the snow ablation optimiser (Deng & Liu, ESWA 225:120069, 2023; its authors' MATLAB). The elite pool is
{G (best), second, third, mean of the best half}; X_bar the population centroid; RB ~ N(0, 1) per element
(Brownian motion). A random split gives N_a explorers and N_b exploiters, N/2 each at first, then N_a += 1 and
N_b -= 1 per iteration until all explore. Explorers move to
``E_k + RB (r1 (G - x) + (1 - r1)(X_bar - x))`` with E_k drawn from the pool, r1 ~ U(0, 1) per explorer.

The MISAO changes (names from the abstract; operators [R]):

1. tent chaos plus elite opposition-based initialisation: N tent-map points and their opposites
   ``k (a + b) - x`` (k ~ U(0, 1) per point, a and b the per-dimension bounds of the best 20 %), best N of 2N;
2. greedy selection: a new position replaces the old one only if it is better;
3. Harris-hawks exploitation (Heidari et al. 2019) replaces SAO's degree-day exploitation for the N_b
   exploiters: ``E = 2 E0 (1 - t/T)``, E0 ~ U[-1, 1], jump ``J = 2 (1 - r)``; soft besiege (|E| >= 0.5)
   ``(G - x) - E |J G - x|``, hard besiege ``G - E |G - x|``; for half the hawks (a draw < 0.5) the progressive
   rapid dives ``Y = G - E |J G - z|`` (z = x, or the population mean under hard besiege) and
   ``Z = Y + S LF`` (S ~ U(0, 1), Levy flight ``LF = 0.01 u sigma / |v|^(1/beta)``, beta = 1.5, in units of
   the variables as in HHO), each kept if better;
4. the abstract's fourth strategy is cut off ("final...") in every copy seen: a Cauchy perturbation of the best,
   ``G + G C`` (C standard Cauchy per dimension), kept if better (``cauchy``; off reproduces MISAO without it).

The tent map is reseeded where floating point collapses it onto its fixed points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.baselines.budget import Budget
from planners.baselines.params import check_fraction, check_int
from planners.baselines.waypoints import Array

__all__ = ["MISAOParams", "levy", "misao", "tent"]


@dataclass(frozen=True, kw_only=True)
class MISAOParams:
    """MISAO parameters (see the module docstring)."""

    pop: int = 50
    elite: float = 0.2
    levy_beta: float = 1.5
    cauchy: bool = True

    def __post_init__(self) -> None:
        check_int("pop", self.pop, 4)
        check_fraction("elite", self.elite)
        if not 0.0 < self.levy_beta <= 2.0:
            raise ValueError(f"levy_beta: must be in (0, 2], got {self.levy_beta!r}")
        if not isinstance(self.cauchy, bool):
            raise ValueError(f"cauchy: must be true or false, got {self.cauchy!r}")


def tent(rng: np.random.Generator, n: int, d: int) -> Array:
    """``(n, d)`` points of the tent map in (0, 1), one random seed per dimension."""
    c = rng.uniform(0.01, 0.99, d)
    out = np.empty((n, d))
    for i in range(n):
        out[i] = c
        c = np.where(c < 0.5, 2 * c, 2 * (1 - c))
        stuck = (c < 1e-9) | (c > 1 - 1e-9) | np.isin(c, (0.25, 0.5, 0.75))
        c = np.where(stuck, rng.uniform(0.01, 0.99, d), c)
    return out


def levy(rng: np.random.Generator, shape: tuple[int, int], beta: float) -> Array:
    """Levy-flight steps of Mantegna's algorithm, scaled by 0.01 as in HHO."""
    sigma = (
        math.gamma(1 + beta)
        * math.sin(math.pi * beta / 2)
        / (math.gamma((1 + beta) / 2) * beta * 2 ** ((beta - 1) / 2))
    ) ** (1 / beta)
    u = rng.standard_normal(shape) * sigma
    v = rng.standard_normal(shape)
    return np.asarray(0.01 * u / np.abs(v) ** (1 / beta))


def misao(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: MISAOParams
) -> None:
    """Minimise ``budget``'s objective over the box until the budget is spent."""
    N, D = p.pop, lower.size
    x, f = _initial(budget, lower, upper, init, rng, p)
    n_explore = N // 2
    while not budget.exhausted:
        tau = budget.progress
        order = np.argsort(f, kind="stable")
        G = x[order[0]]
        pool = np.stack([G, x[order[1]], x[order[2]], x[order[: max(N // 2, 1)]].mean(axis=0)])
        centre = x.mean(axis=0)
        index = rng.permutation(N)
        explorers, hawks = index[:n_explore], index[n_explore:]
        cand = x.copy()
        r1 = rng.random((len(explorers), 1))
        brown = rng.standard_normal((len(explorers), D))
        elite = pool[rng.integers(0, 4, len(explorers))]
        cand[explorers] = elite + brown * (r1 * (G - x[explorers]) + (1 - r1) * (centre - x[explorers]))
        divers = _besiege(x, cand, hawks, G, tau, rng)
        cand = np.clip(cand, lower, upper)
        fc = budget(cand)
        better = fc < f
        x[better], f[better] = cand[better], fc[better]
        _dives(budget, x, f, divers, G, tau, rng, p.levy_beta, lower, upper)
        if p.cauchy and not budget.exhausted:
            b = int(np.argmin(f))
            trial = np.clip(x[b] + x[b] * rng.standard_cauchy(D), lower, upper)
            ft = budget(trial[None, :])[0]
            if ft < f[b]:
                x[b], f[b] = trial, ft
        n_explore = min(n_explore + 1, N)


def _initial(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: MISAOParams
) -> tuple[Array, Array]:
    """Tent-map population and its elite-based opposites; the best ``pop`` of both."""
    N = p.pop
    x = init[0] + tent(rng, N, lower.size) * (init[1] - init[0])
    f = budget(x)
    elite = x[np.argsort(f, kind="stable")[: max(2, round(p.elite * N))]]
    a, b = elite.min(axis=0), elite.max(axis=0)
    opposite = np.clip(rng.random((N, 1)) * (a + b) - x, lower, upper)
    fo = budget(opposite)
    both, fb = np.vstack([x, opposite]), np.concatenate([f, fo])
    keep = np.argsort(fb, kind="stable")[:N]
    return both[keep].copy(), fb[keep].copy()


def _besiege(
    x: Array, cand: Array, hawks: npt.NDArray[np.int64], G: Array, tau: float, rng: np.random.Generator
) -> npt.NDArray[np.int64]:
    """Write the HHO besiege moves of the hawks into ``cand``; return the hawks that also dive."""
    k = len(hawks)
    if k == 0:
        return hawks
    E = (2 * rng.uniform(-1, 1, k) * (1 - tau))[:, None]
    J = (2 * (1 - rng.random(k)))[:, None]
    soft = np.abs(E) >= 0.5
    xh = x[hawks]
    cand[hawks] = np.where(soft, (G - xh) - E * np.abs(J * G - xh), G - E * np.abs(G - xh))
    return hawks[rng.random(k) < 0.5]


def _dives(
    budget: Budget, x: Array, f: Array, divers: npt.NDArray[np.int64], G: Array, tau: float, rng: np.random.Generator,
    beta: float, lower: Array, upper: Array,
) -> None:  # fmt: skip
    """HHO's progressive rapid dives Y and Y + S LF for the diving hawks, each kept if better."""
    k = len(divers)
    if k == 0 or budget.exhausted:
        return
    D = x.shape[1]
    E = (2 * rng.uniform(-1, 1, k) * (1 - tau))[:, None]
    J = (2 * (1 - rng.random(k)))[:, None]
    base = np.where(np.abs(E) >= 0.5, x[divers], x.mean(axis=0))
    Y = np.clip(G - E * np.abs(J * G - base), lower, upper)
    Z = np.clip(Y + rng.random((k, D)) * levy(rng, (k, D), beta), lower, upper)
    fy = budget(Y)
    fz = budget(Z)
    for trial, ft in ((Y, fy), (Z, fz)):
        better = ft < f[divers]
        x[divers[better]], f[divers[better]] = trial[better], ft[better]
