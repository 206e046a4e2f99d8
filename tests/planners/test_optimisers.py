"""The six optimiser cores on analytic functions with known optima (shifted, so that no method is helped by a
bias towards the coordinate origin), and the budget they run under."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from planners.baselines.ba import BAParams, ba
from planners.baselines.budget import Budget, BudgetParams
from planners.baselines.icssa import ICSSAParams, icssa, pwlcm
from planners.baselines.iwoa import IWOAParams, improved_tent, iwoa
from planners.baselines.misao import MISAOParams, levy, misao, tent
from planners.baselines.pso import PSOParams, pso
from planners.baselines.spso import SPSOParams

D = 10
SHIFT = np.linspace(-1.5, 2.5, D)
LOWER, UPPER = np.full(D, -5.12), np.full(D, 5.12)

OPTIMISERS: dict[str, tuple[Callable[..., None], Any]] = {
    "pso": (pso, PSOParams()),
    "spso": (pso, SPSOParams()),
    "icssa": (icssa, ICSSAParams()),
    "ba": (ba, BAParams()),
    "iwoa": (iwoa, IWOAParams()),
    "misao": (misao, MISAOParams()),
}


def sphere(X: np.ndarray) -> np.ndarray:
    return np.asarray(np.sum((X - SHIFT) ** 2, axis=1))


def rastrigin(X: np.ndarray) -> np.ndarray:
    Z = X - SHIFT
    return np.asarray(10 * D + np.sum(Z**2 - 10 * np.cos(2 * math.pi * Z), axis=1))


def _minimise(name: str, f: Callable[[np.ndarray], np.ndarray], seed: int, nfe: int = 5000) -> Budget:
    optimiser, params = OPTIMISERS[name]
    budget = Budget(f, BudgetParams(nfe=nfe))
    optimiser(budget, LOWER, UPPER, (LOWER, UPPER), np.random.default_rng(seed), params)
    return budget


def _random_median(f: Callable[[np.ndarray], np.ndarray]) -> float:
    X = LOWER + np.random.default_rng(0).random((1000, D)) * (UPPER - LOWER)
    return float(np.median(f(X)))


# Thresholds from the measured medians at 5e3 evaluations over 10 seeds (sphere: pso 3e-4, spso 8e-8,
# icssa 0.14, ba 2.0, iwoa 0.27, misao 2e-12; Rastrigin: 12, 8.5, 27, 65, 35, 9.5), with headroom.
SPHERE_MAX = {"pso": 0.01, "spso": 0.01, "icssa": 1.0, "ba": 10.0, "iwoa": 2.0, "misao": 0.01}
RASTRIGIN_MAX = {"pso": 30.0, "spso": 30.0, "icssa": 45.0, "ba": 100.0, "iwoa": 60.0, "misao": 30.0}


@pytest.mark.parametrize("name", sorted(OPTIMISERS))
def test_sphere_optimum_is_approached(name: str) -> None:
    runs = [_minimise(name, sphere, seed) for seed in range(3)]
    best = float(np.median([b.best_f for b in runs]))
    assert best <= SPHERE_MAX[name] < 0.1 * _random_median(sphere)
    closest = min(runs, key=lambda b: b.best_f)
    assert closest.best_x is not None
    assert float(np.linalg.norm(closest.best_x - SHIFT)) <= math.sqrt(SPHERE_MAX[name])  # near the known optimum


@pytest.mark.parametrize("name", sorted(OPTIMISERS))
def test_rastrigin_improves_far_beyond_random_search(name: str) -> None:
    best = float(np.median([_minimise(name, rastrigin, seed).best_f for seed in range(3)]))
    assert 0.0 <= best <= RASTRIGIN_MAX[name] < 0.6 * _random_median(rastrigin)


@pytest.mark.parametrize("name", sorted(OPTIMISERS))
def test_same_seed_same_result_and_budget_is_exact(name: str) -> None:
    a, b, c = _minimise(name, sphere, 7, 1234), _minimise(name, sphere, 7, 1234), _minimise(name, sphere, 8, 1234)
    assert a.best_x is not None and b.best_x is not None and c.best_x is not None
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert not np.array_equal(a.best_x, c.best_x)
    assert a.evaluations == 1234 and a.stop == "nfe"


def test_budget_cuts_the_last_batch_and_stops_on_the_clock() -> None:
    calls: list[int] = []

    def f(X: np.ndarray) -> np.ndarray:
        calls.append(len(X))
        return np.asarray(np.sum(X**2, axis=1))

    budget = Budget(f, BudgetParams(nfe=25))
    budget(np.ones((20, 2)))
    out = budget(np.zeros((20, 2)))
    assert calls == [20, 5] and budget.exhausted and budget.stop == "nfe"
    assert np.all(out[:5] == 0) and np.all(np.isinf(out[5:]))
    assert budget.best_f == 0.0 and budget.trace().tolist() == [[20, 2.0], [25, 0.0]]
    late = Budget(f, BudgetParams(nfe=100, time_limit_s=1e-9))
    assert late.exhausted and late.stop == "time" and np.all(np.isinf(late(np.ones((3, 2)))))


@pytest.mark.parametrize("generator", [lambda r, n, d: pwlcm(r, n, d, 0.4), improved_tent, tent])
def test_chaotic_initialisers_fill_the_unit_box(generator: Callable[..., np.ndarray]) -> None:
    points = generator(np.random.default_rng(1), 500, 4)
    assert points.shape == (500, 4) and np.all(points >= 0) and np.all(points < 1)
    # no collapse onto a fixed point: every dimension spreads over the interval
    assert np.all(points.std(axis=0) > 0.2) and len(np.unique(points[:, 0])) > 450


def test_levy_steps_are_heavy_tailed() -> None:
    steps = levy(np.random.default_rng(2), (20000, 1), 1.5).ravel()
    assert abs(float(np.median(steps))) < 0.002
    assert float(np.quantile(np.abs(steps), 0.999)) > 20 * float(np.quantile(np.abs(steps), 0.5))
