"""The evaluation budget every optimiser runs under: counts objective evaluations, keeps the best point found and
a convergence trace, and stops at ``nfe`` evaluations or a wall-clock cap.

Budgets are counted in evaluations, not iterations (the harness note, Sec. 7.2), so methods with different
population sizes and extra evaluations per iteration (opposition steps, greedy probes) spend the same amount.
A batch larger than what is left is evaluated only up to the budget: the rows past it get ``inf`` and are
not counted, so no optimiser ever spends more than ``nfe``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Budget", "BudgetParams", "Objective"]

Objective = Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]
"""A batch objective: ``(P, D)`` decision vectors in, ``(P,)`` costs out (lower is better)."""


@dataclass(frozen=True, kw_only=True)
class BudgetParams:
    """How long an optimiser may run.

    Attributes
    ----------
    nfe
        Objective evaluations allowed (each row of a batch is one).
    time_limit_s
        Wall-clock cap in seconds. Runs that hit it are no longer reproducible from the seed alone; the stop
        reason says which limit ended the run.
    """

    nfe: int = 20_000
    time_limit_s: float = 30.0

    def __post_init__(self) -> None:
        if isinstance(self.nfe, bool) or not isinstance(self.nfe, int) or self.nfe < 1:
            raise ValueError(f"nfe: must be an integer >= 1, got {self.nfe!r}")
        if not (
            isinstance(self.time_limit_s, int | float) and self.time_limit_s > 0 and math.isfinite(self.time_limit_s)
        ):
            raise ValueError(f"time_limit_s: must be a finite number > 0, got {self.time_limit_s!r}")


class Budget:
    """Wraps a batch objective; optimisers call it until ``exhausted``."""

    def __init__(self, objective: Objective, params: BudgetParams) -> None:
        self._objective = objective
        self.nfe = params.nfe
        self.time_limit_s = float(params.time_limit_s)
        self.evaluations = 0
        self.best_f = math.inf
        self.best_x: npt.NDArray[np.float64] | None = None
        self.stop = ""
        self._trace: list[tuple[int, float]] = []
        self._started = time.perf_counter()

    @property
    def exhausted(self) -> bool:
        """No evaluation is left, or the wall-clock cap has passed (``stop`` says which)."""
        if self.evaluations >= self.nfe:
            self.stop = "nfe"
        elif time.perf_counter() - self._started > self.time_limit_s:
            self.stop = "time"
        return bool(self.stop)

    @property
    def progress(self) -> float:
        """Fraction of the evaluation budget spent, in [0, 1] (the ``t / T`` of the optimisers' schedules)."""
        return min(self.evaluations / self.nfe, 1.0)

    def __call__(self, X: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Costs of the rows of ``X``; rows past the remaining budget (or after the cap) are ``inf``."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        out = np.full(X.shape[0], math.inf)
        n = 0 if self.exhausted else min(X.shape[0], self.nfe - self.evaluations)
        if n == 0:
            return out
        f = np.asarray(self._objective(X[:n]), dtype=np.float64)
        f = np.where(np.isnan(f), math.inf, f)
        out[:n] = f
        self.evaluations += n
        best = int(np.argmin(f))
        if f[best] < self.best_f:
            self.best_f = float(f[best])
            self.best_x = X[best].copy()
        self._trace.append((self.evaluations, self.best_f))
        return out

    def trace(self) -> npt.NDArray[np.float64]:
        """``(n, 2)``: evaluations spent and the best cost so far, one row per batch."""
        return np.asarray(self._trace, dtype=np.float64).reshape(-1, 2)
