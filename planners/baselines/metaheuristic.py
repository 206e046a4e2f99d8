"""A metaheuristic as a path planner: an optimiser core, an encoding and the shared objective
(``planners.baselines.waypoints``), run under an evaluation budget and a seed.

Shared choices [the harness note, Sec. 3-4; R where the sources are silent]:

- the decision box is the bounds shrunk by 0.5 m (E4) or SPSO's spherical box (E1);
- the initial population is drawn by each method's own generator (uniform, or its chaotic map) in a box
  around the straight start-goal line, +- ``init_spread / 2`` of the range on each axis (default 0.5: a
  quarter of the map either side), clipped to the bounds; ``init_spread = 1`` is the whole box, the
  literature's "uniform in the bounds". Waypoints drawn uniformly in the whole 3-D box of these maps almost
  never give a flyable path within 2e4 evaluations, so the default is the common "line + noise" start;
- the returned path is the best point ever evaluated (``Budget``), decoded; whether it is flyable is for the
  pipeline's end check to say.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planners.baselines.budget import Budget, BudgetParams
from planners.baselines.common import Baseline, BaselinePath, make_rng, split_params
from planners.baselines.params import check_fraction, check_int
from planners.baselines.waypoints import Array, CartesianWaypoints, PathObjective, SphericalChain, default_waypoints
from planners.scenario import Scenario
from planners.search import SearchOutcome
from planners.world import CollisionChecker

__all__ = ["PathParams", "metaheuristic_baseline"]

Optimiser = Callable[[Budget, Array, Array, tuple[Array, Array], np.random.Generator, Any], None]


@dataclass(frozen=True, kw_only=True)
class PathParams(BudgetParams):
    """Parameters shared by the metaheuristic planners.

    Attributes
    ----------
    seed
        Seed of the run's random generator (with the planner's name): same seed, same path.
    nfe, time_limit_s
        Evaluation budget and wall-clock cap (``BudgetParams``).
    waypoints
        Intermediate waypoints K (E4) or chain nodes n (E1); 0 picks the default (E4: ``default_waypoints``,
        E1: 10 as in SPSO).
    init_spread
        Width of the initial box around the start-goal line, as a fraction of the range (1: the whole box).
    """

    seed: int = 0
    waypoints: int = 0
    init_spread: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("seed", self.seed, 0)
        check_int("waypoints", self.waypoints, 0)
        check_fraction("init_spread", self.init_spread)


def metaheuristic_baseline(
    name: str, summary: str, optimiser: Optimiser, params_type: type[Any], encoding: str = "cartesian"
) -> Baseline:
    """The registry entry of an optimiser on an encoding (``"cartesian"`` E4 or ``"spherical"`` E1)."""

    def validate(params: Mapping[str, Any]) -> object:
        return split_params(params, PathParams, params_type)

    def run(scenario: Scenario, checker: CollisionChecker, params: Mapping[str, Any]) -> BaselinePath:
        shared, own = split_params(params, PathParams, params_type)
        started = time.perf_counter()
        start = np.asarray(scenario.start_enu_m, dtype=np.float64)
        goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
        enc: CartesianWaypoints | SphericalChain
        if encoding == "spherical":
            enc = SphericalChain.build(checker, start, goal, shared.waypoints or 10, scenario.vehicle.max_pitch_deg)
        else:
            enc = CartesianWaypoints.build(checker, start, goal, shared.waypoints or default_waypoints(start, goal))
        objective = PathObjective.build(checker, start, goal, scenario.vehicle.max_turn_deg)
        setup_ms = (time.perf_counter() - started) * 1e3

        def cost(X: Array) -> Array:
            return objective(enc.decode(X))

        budget = Budget(cost, BudgetParams(nfe=shared.nfe, time_limit_s=shared.time_limit_s))
        optimiser(budget, enc.lower, enc.upper, enc.init_box(shared.init_spread), make_rng(name, shared.seed), own)
        assert budget.best_x is not None  # the first batch is always evaluated
        path = enc.decode(budget.best_x[None, :])[0]
        return BaselinePath(
            outcome=SearchOutcome.FOUND,
            path_enu_m=path,
            waypoints_enu_m=path,
            stages={"search": path},
            work=budget.evaluations,
            convergence=budget.trace(),
            setup_ms=setup_ms,
        )

    return Baseline(summary=summary, stochastic=True, run=run, validate=validate)
