"""The planning pipeline and the registry of named planners (the static part of MSF-MTPO, paper Sec. 6).

``plan(scenario, planner="msf-mtpo", **params)`` builds the world model, runs the grid search, the
inflection-point correction and the tangent-circle smoothing that the named planner enables, verifies the
result against the true obstacle shapes and the vehicle limits, and returns a ``PlanResult``. Failure to find a
path is a status value; bad parameters raise ``ValueError`` naming the parameter.

Registered planners (one pipeline, different stages on; see ``PLANNERS``):

- ``msf-mtpo``: bidirectional A* with the adaptive neighbourhood, DP pruning (then corner sliding),
  tangent-circle smoothing; when that path breaks a limit, the limit-aware stage (``planners.turn_search``:
  a search over (node, incoming move) states within ``max_turn_deg``, turn-limited pruning, smoothing);
- ``astar``: plain A* (26 moves), the raw grid path;
- ``bidir-astar``: bidirectional A*, the raw grid path;
- ``astar-greedy``: plain A* followed by the paper's greedy pruning (the baseline of the acceptance check).

``PIPELINES`` holds these; ``PLANNERS`` adds the planners outside the pipeline (``planners.baselines``: the
paper's baselines and pure peers), which ``plan`` runs on the same collision checker and end check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.admission import LatticeLimits, admit
from planners.baselines import BASELINES, Baseline
from planners.inflection import PruneParams, prune_path, slide_vertices, turning_points
from planners.metrics import PathMetrics, measure_path
from planners.scenario import Scenario
from planners.search import SearchOutcome, SearchParams, SearchResult, grid_search
from planners.tangent_smoothing import SmoothParams, smooth_path
from planners.turn_search import turn_prune, turn_search
from planners.world import CollisionChecker, Points3, build_world

__all__ = ["PIPELINES", "PLANNERS", "PipelineParams", "PlanResult", "PlanStatus", "plan", "plan_baseline"]


class PlanStatus(Enum):
    """Outcome of a planning request (OMPL's ``PlannerStatus``, reduced to what this pipeline can report)."""

    EXACT = "exact"
    NO_PATH = "no_path"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    BUDGET_EXHAUSTED = "budget_exhausted"
    INFEASIBLE = "infeasible"
    """A path was found, but the end check says it breaks the clearance, the bounds or a vehicle limit (pitch,
    turn); ``violations`` lists each finding. Never to be flown: only ``EXACT`` plans are."""


@dataclass(frozen=True, kw_only=True)
class PipelineParams:
    """Which stages run, and their parameters.

    Attributes
    ----------
    neighbourhood, bidirectional, max_expansions
        Grid search (see ``SearchParams``).
    prune
        ``"dp"``, ``"greedy"`` or ``"none"``.
    prune_candidates, length_slack
        See ``PruneParams``.
    slide
        After DP pruning, slide corners along their legs to shorten the path (``slide_vertices``).
    refine_grid
        When the grid at the scenario's resolution (nodes at cell centres) has no path, search again with the
        nodes at the cell corners, then at half the cell size, before reporting ``no_path``: a passage narrower
        than a cell (a small window) can fall between the nodes of one lattice and hold those of another.
    smooth
        Run tangent-circle smoothing.
    budget_s
        Wall-clock budget of the whole plan (s), beside ``max_expansions``; ``None``: none. A plan that would
        take longer ends as ``budget_exhausted``. The search runs in growing rounds of expansions, each sized to fit
        in the time left, and the clock is read between rounds and between stages (not while building the world).
    max_lattice_nodes, max_lattice_bytes
        Lattice limits (``planners.admission.LatticeLimits``): a scenario whose lattice at its resolution exceeds
        them is refused with ``ValueError`` naming ``resolution_m``; the refined lattices (``refine_grid``) that
        exceed them are skipped.
    limit_search
        When the path breaks a vehicle limit (turn, pitch) or the clearance, plan again with the limit-aware search
        and pruning (``planners.turn_search``) before reporting ``infeasible``.
    lam, scale_m, arc_step_deg, max_shrinks
        Smoothing (see ``SmoothParams``); ``arc_step_deg`` is capped by the vehicle's ``max_turn_deg``.
    """

    neighbourhood: int = 26
    bidirectional: bool = True
    max_expansions: int = 50_000_000
    prune: str = "dp"
    prune_candidates: str = "turns"
    length_slack: float = 0.01
    slide: bool = True
    smooth: bool = True
    refine_grid: bool = True
    limit_search: bool = True
    lam: float = 1.0
    scale_m: float = 1.0
    arc_step_deg: float = 10.0
    max_shrinks: int = 4
    budget_s: float | None = None
    max_lattice_nodes: int = LatticeLimits().max_nodes
    max_lattice_bytes: int = LatticeLimits().max_bytes

    def __post_init__(self) -> None:
        budget = self.budget_s
        if budget is not None and (
            isinstance(budget, bool) or not isinstance(budget, int | float) or not 0.0 < budget <= 1e6
        ):
            raise ValueError(f"budget_s: must be a number of seconds in (0, 1e6] or None, got {budget!r}")
        for name in ("max_lattice_nodes", "max_lattice_bytes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")
        if self.prune not in ("dp", "greedy", "none"):
            raise ValueError(f"prune: must be 'dp', 'greedy' or 'none', got {self.prune!r}")
        for name in ("bidirectional", "slide", "smooth", "refine_grid", "limit_search"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: must be true or false, got {getattr(self, name)!r}")
        self.search_params()
        self.prune_params()
        self.smooth_params(180.0)

    def lattice_limits(self) -> LatticeLimits:
        return LatticeLimits(max_nodes=self.max_lattice_nodes, max_bytes=self.max_lattice_bytes)

    def search_params(self) -> SearchParams:
        return SearchParams(
            neighbourhood=self.neighbourhood, bidirectional=self.bidirectional, max_expansions=self.max_expansions
        )

    def prune_params(self) -> PruneParams:
        return PruneParams(
            method=self.prune if self.prune != "none" else "dp",
            candidates=self.prune_candidates,
            length_slack=self.length_slack,
        )

    def smooth_params(self, max_turn_deg: float) -> SmoothParams:
        return SmoothParams(
            lam=self.lam,
            scale_m=self.scale_m,
            arc_step_deg=min(self.arc_step_deg, max_turn_deg),
            max_shrinks=self.max_shrinks,
        )


PIPELINES: dict[str, PipelineParams] = {
    "msf-mtpo": PipelineParams(),
    "astar": PipelineParams(bidirectional=False, prune="none", smooth=False, limit_search=False),
    "bidir-astar": PipelineParams(bidirectional=True, prune="none", smooth=False, limit_search=False),
    "astar-greedy": PipelineParams(bidirectional=False, prune="greedy", smooth=False, limit_search=False),
}

PLANNERS: dict[str, PipelineParams | Baseline] = {**PIPELINES, **BASELINES}


@dataclass(frozen=True, kw_only=True)
class PlanResult:
    """A plan: the flyable path, its stages, metrics and timings (ENU metres, ms)."""

    planner: str
    status: PlanStatus
    path_enu_m: Points3
    waypoints_enu_m: Points3
    stages: dict[str, Points3]
    metrics: PathMetrics | None
    timing_ms: dict[str, float]
    expansions: int
    violations: tuple[str, ...] = field(default=())
    grid: dict[str, float] = field(default_factory=dict)
    convergence: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    """``(n, 2)`` evaluations and best objective so far, for the optimiser baselines (whose ``expansions`` count
    objective evaluations; a sampling planner's count its samples)."""

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.EXACT


def _params_for(planner: str, overrides: dict[str, Any]) -> PipelineParams:
    if planner not in PIPELINES:
        raise ValueError(f"planner: unknown planner {planner!r} (known: {', '.join(sorted(PLANNERS))})")
    known = {f.name for f in fields(PipelineParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown parameter (known: {', '.join(sorted(known))})")
    return replace(PIPELINES[planner], **overrides)


def _violations(path: Points3, checker: CollisionChecker, scenario: Scenario, metrics: PathMetrics) -> list[str]:
    """Independent end check of the flyable path: bounds, clearance against true shapes, pitch, turn."""
    found = []
    w = checker.world
    if np.any(path < w.lower_m - 1e-9) or np.any(path > w.upper_m + 1e-9):
        found.append("path leaves the bounds")
    if metrics.min_clearance_m < scenario.vehicle.r_safe_m - 1e-6:
        found.append(f"clearance {metrics.min_clearance_m:.3f} m < r_safe {scenario.vehicle.r_safe_m:g} m")
    if metrics.max_pitch_deg > scenario.vehicle.max_pitch_deg + 1e-6:
        found.append(f"pitch {metrics.max_pitch_deg:.2f} deg > max_pitch_deg {scenario.vehicle.max_pitch_deg:g}")
    if metrics.max_vertex_turn_deg > scenario.vehicle.max_turn_deg + 1e-6:
        found.append(f"turn {metrics.max_vertex_turn_deg:.2f} deg > max_turn_deg {scenario.vehicle.max_turn_deg:g}")
    return found


def _failed(planner: str, status: PlanStatus, timing: dict[str, float], expansions: int) -> PlanResult:
    empty = np.empty((0, 3))
    return PlanResult(
        planner=planner,
        status=status,
        path_enu_m=empty,
        waypoints_enu_m=empty,
        stages={"search": empty, "pruned": empty, "smoothed": empty},
        metrics=None,
        timing_ms=timing,
        expansions=expansions,
    )


class _Clock:
    def __init__(self, budget_s: float | None = None) -> None:
        self.timing: dict[str, float] = {}
        self._last = time.perf_counter()
        self._first = self._last
        self._deadline = math.inf if budget_s is None else self._first + budget_s

    def left_s(self) -> float:
        """Seconds left of the budget (``inf`` without one)."""
        return self._deadline - time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timing[name] = self.timing.get(name, 0.0) + (now - self._last) * 1e3
        self._last = now

    def total(self) -> dict[str, float]:
        self.timing["total"] = (time.perf_counter() - self._first) * 1e3
        return self.timing


def _lattices(scenario: Scenario, refine: bool) -> list[tuple[float, float]]:
    """(resolution_m, node_offset) pairs to try in order."""
    res = scenario.resolution_m
    return [(res, 0.5), (res, 0.0), (res / 2, 0.5), (res / 2, 0.0)] if refine else [(res, 0.5)]


_EXHAUSTED = SearchResult(
    outcome=SearchOutcome.BUDGET_EXHAUSTED, path_enu_m=np.empty((0, 3)), cost_m=math.inf, expansions=0
)
_FIRST_ROUND = 1000  # expansions of the first timed search round at least: safe even at ~1 ms per expansion
_FIRST_SHARE, _SLOW_EXPANSION_S = 0.1, 20e-6
"""The first round may also spend a tenth of the budget at 20 us per expansion (about 13x the measured cost), so
that the searches of ordinary maps finish in one round (a failed round of 1000 cost the paper maps 2.7 ms)."""
_GROWTH = 8  # each next round up to 8x longer: the rounds before the last cost at most 1/7 of it


def _timed_search(
    checker: CollisionChecker, start: Points3, goal: Points3, params: SearchParams, clock: _Clock
) -> SearchResult:
    """``grid_search`` within the clock's budget: rounds of growing expansion budgets, each sized by the rate the
    last one measured so that it ends before the deadline (numba kernels cannot read the clock cheaply). A search
    that needs more ends ``BUDGET_EXHAUSTED``; the result is the last round's, the same as one untimed search."""
    if clock.left_s() == math.inf:
        return grid_search(checker, start, goal, params)
    if clock.left_s() <= 0.0:
        return _EXHAUSTED
    first = max(_FIRST_ROUND, int(clock.left_s() * _FIRST_SHARE / _SLOW_EXPANSION_S))
    budget = min(first, params.max_expansions)
    while True:
        begun = time.perf_counter()
        found = grid_search(checker, start, goal, replace(params, max_expansions=budget))
        if found.outcome is not SearchOutcome.BUDGET_EXHAUSTED or budget >= params.max_expansions:
            return found
        rate = found.expansions / max(time.perf_counter() - begun, 1e-6)
        affordable = int(rate * clock.left_s() * 0.9)
        if affordable <= budget:
            return found
        budget = min(params.max_expansions, _GROWTH * budget, affordable)


def _out_of_time(planner: str, clock: _Clock, expansions: int, grid: dict[str, float]) -> PlanResult | None:
    if clock.left_s() > 0.0:
        return None
    return replace(_failed(planner, PlanStatus.BUDGET_EXHAUSTED, clock.total(), expansions), grid=grid)


_MAX_DP_CANDIDATES = 1000
"""DP pruning takes O(n^2) memory and O(n^3) time in its n candidate points (a serpentine of 400 walls: 1600
candidates, 6.4 s; 800 walls: 67 s): above this, the greedy rule prunes instead (and the limit-aware stage keeps its
turn-limited path unpruned)."""


def _affordable(raw: Points3, params: PruneParams) -> PruneParams:
    if params.method != "dp" or len(raw) <= _MAX_DP_CANDIDATES:
        return params  # (the candidates are some of the raw points: no need to count the turning points)
    n = len(turning_points(raw, params.turn_threshold_deg)) + 2 if params.candidates == "turns" else len(raw)
    return params if n <= _MAX_DP_CANDIDATES else replace(params, method="greedy")


def _fits(scenario: Scenario, limits: LatticeLimits, res: float, offset: float) -> bool:
    try:
        admit(scenario, limits, res, offset)
    except ValueError:
        return False
    return True


def plan(scenario: Scenario, planner: str = "msf-mtpo", **params: Any) -> PlanResult:
    """Plan a flyable path for the scenario with a registered planner; ``params`` override its defaults.

    Raises ``ValueError`` for unknown parameters and for a lattice over the limits (``max_lattice_nodes``,
    ``max_lattice_bytes``), naming the field and the size asked for.
    """
    if planner in BASELINES:
        return plan_baseline(scenario, planner, BASELINES[planner], **params)
    settings = _params_for(planner, params)
    limits = settings.lattice_limits()
    admit(scenario, limits)
    clock = _Clock(settings.budget_s)
    longest = math.sqrt(3.0) if settings.neighbourhood == 26 else math.sqrt(12.0)
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    expansions = 0
    attempts = 0
    for res, offset in _lattices(scenario, settings.refine_grid):
        if attempts > 0 and not _fits(scenario, limits, res, offset):
            continue  # refine only within the lattice limits
        if attempts > 0 and clock.left_s() <= 0.0:
            found = _EXHAUSTED  # no path on the lattices tried, and no time to try the finer ones
            break
        attempts += 1
        checker = CollisionChecker(
            build_world(scenario, longest_move_cells=longest, node_offset=offset, resolution_m=res)
        )
        clock.lap("world")
        if not checker.is_valid(start):
            return _failed(planner, PlanStatus.INVALID_START, clock.total(), 0)
        if not checker.is_valid(goal):
            return _failed(planner, PlanStatus.INVALID_GOAL, clock.total(), 0)
        found = _timed_search(checker, start, goal, settings.search_params(), clock)
        clock.lap("search")
        expansions += found.expansions
        if found.outcome is not SearchOutcome.NO_PATH:
            break
    grid = {"resolution_m": res, "node_offset": offset, "attempts": float(attempts)}
    if found.outcome is not SearchOutcome.FOUND:
        status = PlanStatus.NO_PATH if found.outcome is SearchOutcome.NO_PATH else PlanStatus.BUDGET_EXHAUSTED
        return replace(_failed(planner, status, clock.total(), expansions), grid=grid)
    raw = found.path_enu_m
    late = _out_of_time(planner, clock, expansions, grid)
    if late is not None:
        return late
    pruned = raw if settings.prune == "none" else prune_path(raw, checker, _affordable(raw, settings.prune_params()))
    if settings.prune == "dp" and settings.slide:
        pruned = slide_vertices(pruned, checker)
    clock.lap("prune")
    late = _out_of_time(planner, clock, expansions, grid)
    if late is not None:
        return late
    smoothed = (
        smooth_path(pruned, checker, settings.smooth_params(scenario.vehicle.max_turn_deg))
        if settings.smooth
        else pruned
    )
    clock.lap("smooth")
    metrics = measure_path(smoothed, pruned, checker, expansions=expansions)
    violations = _violations(smoothed, checker, scenario, metrics)
    clock.lap("verify")
    if violations and settings.limit_search:
        within = _plan_within_limits(scenario, planner, settings, clock, expansions)
        if within is not None:
            return within
    return PlanResult(
        planner=planner,
        status=PlanStatus.INFEASIBLE if violations else PlanStatus.EXACT,
        path_enu_m=smoothed,
        waypoints_enu_m=pruned,
        stages={"search": raw, "pruned": pruned, "smoothed": smoothed},
        metrics=metrics,
        timing_ms=clock.total(),
        expansions=expansions,
        violations=tuple(violations),
        grid=grid,
    )


def _plan_within_limits(
    scenario: Scenario, planner: str, settings: PipelineParams, clock: _Clock, expansions: int
) -> PlanResult | None:
    """The plan of the limit-aware stage (``turn_search``), or ``None`` when no lattice holds a path within the
    limits (the caller then reports its own result).

    The search runs with the vehicle's turn limit first: its path, pruned within the limit, is flyable by
    construction. Only where that finds nothing or does not pass the end check, it runs again with a looser limit
    (45, then 90 deg: the 26 moves cannot turn by less than 35 deg in the horizontal), whose corners only the
    smoothing's fillets (chords of at most ``max_turn_deg``) can bring within the limit; the end check decides.
    """
    first: PlanResult | None = None
    limit = scenario.vehicle.max_turn_deg
    for search_turn_deg in [limit] + [t for t in (45.0, 90.0) if t > limit + 1e-9]:
        if clock.left_s() <= 0.0:
            break  # out of budget: the caller reports its own result
        attempt = _limit_attempt(scenario, planner, settings, clock, search_turn_deg)
        if attempt is None:
            continue
        expansions += attempt.expansions
        if attempt.status is PlanStatus.EXACT:
            return replace(attempt, expansions=expansions, timing_ms=clock.total())
        first = first or attempt
    return None if first is None else replace(first, expansions=expansions, timing_ms=clock.total())


def _limit_attempt(
    scenario: Scenario, planner: str, settings: PipelineParams, clock: _Clock, search_turn_deg: float
) -> PlanResult | None:
    """On the first lattice where ``turn_search`` finds a path with corners of at most ``search_turn_deg``: its
    turn-limited pruning, then smoothing; the first of smoothed, pruned and raw path that passes the end check
    (its ``expansions`` are this attempt's)."""
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    attempts = expansions = 0
    for res, offset in _lattices(scenario, settings.refine_grid):
        if clock.left_s() <= 0.0 or not _fits(scenario, settings.lattice_limits(), res, offset):
            continue  # within the budget and the lattice limits only, like the first search
        attempts += 1
        checker = CollisionChecker(build_world(scenario, node_offset=offset, resolution_m=res))
        found = turn_search(checker, start, goal, search_turn_deg, max_expansions=settings.max_expansions)
        expansions += found.expansions
        clock.lap("limit_search")
        if found.outcome is SearchOutcome.FOUND:
            break
    else:
        return None
    raw = found.path_enu_m
    params = settings.prune_params()
    affordable = _affordable(raw, params) == params
    pruned = turn_prune(raw, checker, search_turn_deg, params, slide=settings.slide) if affordable else raw
    clock.lap("prune")
    max_turn = scenario.vehicle.max_turn_deg
    smoothed = smooth_path(pruned, checker, settings.smooth_params(max_turn)) if settings.smooth else pruned
    clock.lap("smooth")
    for path, waypoints in ((smoothed, pruned), (pruned, pruned), (raw, raw)):
        metrics = measure_path(path, waypoints, checker, expansions=expansions)
        violations = _violations(path, checker, scenario, metrics)
        if not violations:
            break
    clock.lap("verify")
    grid = {"resolution_m": res, "node_offset": offset, "attempts": float(attempts)}
    return PlanResult(
        planner=planner,
        status=PlanStatus.INFEASIBLE if violations else PlanStatus.EXACT,
        path_enu_m=path,
        waypoints_enu_m=waypoints,
        stages={"search": raw, "pruned": waypoints, "smoothed": path},
        metrics=metrics,
        timing_ms={},
        expansions=expansions,
        violations=tuple(violations),
        grid={**grid, "limit_search": 1.0, "search_turn_deg": search_turn_deg},
    )


def plan_baseline(scenario: Scenario, planner: str, baseline: Baseline, **params: Any) -> PlanResult:
    """Run a planner outside the pipeline (``BASELINES``, or a peer that wraps another library) on the first
    lattice's collision checker, then measure its path and apply the pipeline's end check to it."""
    baseline.validate(params)
    admit(scenario, LatticeLimits())
    clock = _Clock()
    checker = CollisionChecker(build_world(scenario))
    clock.lap("world")
    ends = ((scenario.start_enu_m, PlanStatus.INVALID_START), (scenario.goal_enu_m, PlanStatus.INVALID_GOAL))
    for point, status in ends:
        if not checker.is_valid(np.asarray(point, dtype=np.float64)):
            return _failed(planner, status, clock.total(), 0)
    found = baseline.run(scenario, checker, params)
    clock.lap("search")
    clock.timing["setup"] = found.setup_ms
    if found.outcome is not SearchOutcome.FOUND:
        status = PlanStatus.NO_PATH if found.outcome is SearchOutcome.NO_PATH else PlanStatus.BUDGET_EXHAUSTED
        return _failed(planner, status, clock.total(), found.work)
    path = found.path_enu_m
    metrics = measure_path(path, found.waypoints_enu_m, checker, expansions=found.work)
    violations = _violations(path, checker, scenario, metrics)
    clock.lap("verify")
    empty = np.empty((0, 3))
    return PlanResult(
        planner=planner,
        status=PlanStatus.INFEASIBLE if violations else PlanStatus.EXACT,
        path_enu_m=path,
        waypoints_enu_m=found.waypoints_enu_m,
        stages={
            "search": found.stages.get("search", path),
            "pruned": found.stages.get("pruned", empty),
            "smoothed": path,
        },
        metrics=metrics,
        timing_ms=clock.total(),
        expansions=found.work,
        violations=tuple(violations),
        convergence=found.convergence,
    )
