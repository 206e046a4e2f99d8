"""What every baseline planner returns to the pipeline, its registry entry, and the shared parameter handling.

A baseline runs on the pipeline's collision checker and returns the path it would fly (``BaselinePath``); the
pipeline then measures it and applies the same end check as to its own plans (``planners.pipeline.plan``), so a
baseline can never report a path as exact that breaks the clearance, the bounds or a vehicle limit.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from planners.scenario import Scenario
from planners.search import SearchOutcome
from planners.world import CollisionChecker, Points3

__all__ = ["Baseline", "BaselinePath", "make_rng", "split_params"]

T = TypeVar("T")


@dataclass(frozen=True, kw_only=True)
class BaselinePath:
    """A baseline's answer: the path (ENU m) from the exact start to the exact goal, or an outcome without one.

    Attributes
    ----------
    outcome
        ``FOUND``, ``NO_PATH`` (proved: the search space is exhausted) or ``BUDGET_EXHAUSTED`` (gave up).
    path_enu_m, waypoints_enu_m
        The flyable polyline and the polyline whose turning points are counted (the same for most baselines).
    stages
        Intermediate paths worth drawing (``search`` for the raw output, ``pruned`` after shortcutting...).
    work
        Node expansions (graph searches), samples drawn (RRT) or objective evaluations (optimisers).
    convergence
        ``(n, 2)``: evaluations and the best objective so far (optimisers only).
    setup_ms
        Time spent building the planner's own world data (a clearance field, a cost array), part of its total.
    """

    outcome: SearchOutcome
    path_enu_m: Points3
    waypoints_enu_m: Points3
    stages: dict[str, Points3] = field(default_factory=dict)
    work: int = 0
    convergence: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    setup_ms: float = 0.0

    @classmethod
    def failed(cls, outcome: SearchOutcome, work: int) -> BaselinePath:
        empty = np.empty((0, 3))
        return cls(outcome=outcome, path_enu_m=empty, waypoints_enu_m=empty, work=work)


@dataclass(frozen=True, kw_only=True)
class Baseline:
    """A registered planner outside the MSF-MTPO pipeline.

    ``validate(params)`` raises ``ValueError`` naming an unknown or bad parameter; ``run(scenario, checker,
    params)`` plans. ``stochastic`` planners take a ``seed`` and give the same path for the same seed.
    """

    summary: str
    stochastic: bool
    run: Callable[[Scenario, CollisionChecker, Mapping[str, Any]], BaselinePath]
    validate: Callable[[Mapping[str, Any]], object]


def split_params(params: Mapping[str, Any], *types: type[Any]) -> list[Any]:
    """Build one instance of each parameter dataclass from the keys it declares; unknown keys are an error."""
    names = [{f.name for f in fields(t)} for t in types]
    known = set().union(*names)
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown parameter (known: {', '.join(sorted(known))})")
    return [t(**{k: v for k, v in params.items() if k in n}) for t, n in zip(types, names, strict=True)]


def make_rng(planner: str, seed: int) -> np.random.Generator:
    """The generator of one run: the seed and a stable id of the planner (so methods draw unrelated streams)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(planner.encode())]))
