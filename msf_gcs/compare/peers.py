"""Peers from other libraries, as ``planners.baselines.Baseline`` entries run through ``planners.plan_baseline``
(the pipeline's collision checker and end check): CMA-ES on the metaheuristics' waypoint encoding (``cma``) and
OMPL's RRT*, Informed RRT* and BIT* (the ``ompl`` wheel) with the project's exact motion validator.

Both libraries are optional (``pip install -e '.[compare]'``): ``available_peers()`` lists only the peers whose
library imports, so a comparison without them skips those methods cleanly.

- CMA-ES (Hansen's ``cma``): the strongest generic black-box optimiser; if it fails on E4 too, the encoding is the
  limit, not the metaphors. In coordinates scaled to the unit box, x0 the straight start-goal line, sigma0 = 0.2,
  the default population ``4 + 3 ln D``, bounds by ``cma``'s boundary handling, IPOP restarts (population doubled,
  x0 drawn in the initial box) while the budget lasts. Normal draws come from the run's own generator (``randn``
  option), so the same seed gives the same path.
- OMPL (Sucan, Moll & Kavraki 2012): ``RealVectorStateSpace(3)`` over the bounds, states valid when
  ``CollisionChecker.is_valid``, motions valid when ``CollisionChecker.check_motion`` (exact capsule and pitch;
  OMPL's own discretised validator clipped corners in 4-21 simplified segments of 7 runs in the project's
  earlier measurements), path-length objective, anytime planning for ``time_s`` seconds, then the usual
  clean-up a user applies, ``PathSimplifier.reduceVertices`` and ``partialShortcutPath`` (through the same exact
  validator; no B-spline smoothing), outside the planning time. Time-bounded anytime planning is not reproducible
  from a seed.
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners import Scenario
from planners.baselines import Baseline, BaselinePath
from planners.baselines.budget import Budget
from planners.baselines.common import split_params
from planners.baselines.metaheuristic import metaheuristic_baseline
from planners.search import SearchOutcome
from planners.world import CollisionChecker

__all__ = ["OMPL_PLANNERS", "CMAParams", "available_peers", "cma_es", "ompl_baseline"]

Array = npt.NDArray[np.float64]

OMPL_PLANNERS = ("RRTstar", "InformedRRTstar", "BITstar")


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


@dataclass(frozen=True, kw_only=True)
class CMAParams:
    """CMA-ES parameters: ``sigma0`` as a fraction of the range; ``popsize`` 0 is ``4 + 3 ln D``."""

    sigma0: float = 0.2
    popsize: int = 0

    def __post_init__(self) -> None:
        if not 0.0 < self.sigma0 <= 1.0:
            raise ValueError(f"sigma0: must be in (0, 1], got {self.sigma0!r}")
        if isinstance(self.popsize, bool) or not isinstance(self.popsize, int) or self.popsize < 0:
            raise ValueError(f"popsize: must be an integer >= 0, got {self.popsize!r}")


def cma_es(
    budget: Budget, lower: Array, upper: Array, init: tuple[Array, Array], rng: np.random.Generator, p: CMAParams
) -> None:
    """IPOP-CMA-ES on the unit-scaled box until the budget is spent (an optimiser of ``metaheuristic_baseline``)."""
    import cma

    span = upper - lower
    D = lower.size
    popsize = p.popsize or int(4 + 3 * math.log(D))
    x0 = ((init[0] + init[1]) / 2 - lower) / span
    while not budget.exhausted:
        options = {
            "bounds": [0.0, 1.0],
            "popsize": popsize,
            "seed": math.nan,
            "randn": lambda lam, n: rng.standard_normal((lam, n)),
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "maxfevals": budget.nfe - budget.evaluations,
        }
        es = cma.CMAEvolutionStrategy(x0, p.sigma0, options)
        while not es.stop() and not budget.exhausted:
            U = np.asarray(es.ask())
            f = budget(lower + np.clip(U, 0.0, 1.0) * span)
            if np.isinf(f).any():
                break
            es.tell(list(U), f.tolist())
        popsize *= 2
        x0 = (init[0] + rng.random(D) * (init[1] - init[0]) - lower) / span


@dataclass(frozen=True, kw_only=True)
class OMPLParams:
    """Planning time of an anytime OMPL planner (s) and the seed given to OMPL's generator."""

    time_s: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.time_s, int | float) and 0 < self.time_s < math.inf):
            raise ValueError(f"time_s: must be a finite number > 0, got {self.time_s!r}")


def _ompl_plan(scenario: Scenario, checker: CollisionChecker, planner: str, p: OMPLParams) -> tuple[Array, Array, int]:
    """OMPL's raw solution and the simplified one (empty arrays without an exact solution), and the motion checks."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(p.seed + 1)
    w = checker.world
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, float(w.lower_m[k]))
        bounds.setHigh(k, float(w.upper_m[k]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: checker.is_valid(np.array([s[0], s[1], s[2]])))

    class ExactMotions(ob.MotionValidator):  # type: ignore[misc]
        checks = 0

        def checkMotion(self, a: Any, b: Any, *_: Any) -> bool:  # noqa: N802 (OMPL's name)
            self.checks += 1
            return checker.check_motion(np.array([a[0], a[1], a[2]]), np.array([b[0], b[1], b[2]]))

    validator = ExactMotions(si)
    si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    start, goal = space.allocState(), space.allocState()
    for k in range(3):
        start[k] = float(scenario.start_enu_m[k])
        goal[k] = float(scenario.goal_enu_m[k])
    pdef.setStartAndGoalStates(start, goal)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    solver = getattr(og, planner)(si)
    solver.setProblemDefinition(pdef)
    solver.setup()
    solver.solve(float(p.time_s))
    if not pdef.hasExactSolution():
        return np.empty((0, 3)), np.empty((0, 3)), validator.checks
    path = pdef.getSolutionPath()
    raw = _states(path)
    simplifier = og.PathSimplifier(si)
    simplifier.reduceVertices(path)
    simplifier.partialShortcutPath(path)
    simplified = _states(path)
    solver.clear()
    return raw, simplified, validator.checks


def _states(path: Any) -> Array:
    points = np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])
    return points.reshape(-1, 3)


def ompl_baseline(planner: str, time_s: float) -> Baseline:
    """An OMPL anytime planner for ``time_s`` seconds, then simplified (``work`` counts motion checks)."""

    def run(scenario: Scenario, checker: CollisionChecker, params: Mapping[str, Any]) -> BaselinePath:
        (p,) = split_params({"time_s": time_s, **params}, OMPLParams)
        raw, points, checks = _ompl_plan(scenario, checker, planner, p)
        if len(points) == 0:
            return BaselinePath.failed(SearchOutcome.BUDGET_EXHAUSTED, checks)
        for end in (raw, points):  # OMPL copies the end states: make them the exact start and goal
            end[0], end[-1] = scenario.start_enu_m, scenario.goal_enu_m
        return BaselinePath(
            outcome=SearchOutcome.FOUND,
            path_enu_m=points,
            waypoints_enu_m=points,
            stages={"search": raw, "pruned": points},
            work=checks,
        )

    return Baseline(
        summary=f"OMPL {planner} for {time_s:g} s with the exact motion validator, then simplified",
        stochastic=True,
        run=run,
        validate=lambda params: split_params({"time_s": time_s, **params}, OMPLParams),
    )


@functools.cache
def available_peers() -> dict[str, Baseline]:
    """The peers whose library is installed, by method name."""
    peers: dict[str, Baseline] = {}
    if _has("cma"):
        peers["cma-es"] = metaheuristic_baseline("cma-es", "IPOP-CMA-ES on K free waypoints", cma_es, CMAParams)
    if _has("ompl"):
        for planner in OMPL_PLANNERS:
            for time_s in (1.0, 10.0):
                name = f"ompl-{planner.lower().replace('star', '-star')}-{time_s:g}s"
                peers[name] = ompl_baseline(planner, time_s)
    return peers
