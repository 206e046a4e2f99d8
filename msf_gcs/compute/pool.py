"""The planning pool: plans run in worker processes behind any ``concurrent.futures.Executor``.

numba's kernels hold the GIL (no ``nogil``), so a plan must never run on the event loop or in its thread pool: it
would stall every other request and the vehicle links. ``PlanningPool`` takes any ``Executor`` (the local process
pool of :func:`process_executor`, or a Dask ``Client.get_executor()`` from ``msf_gcs.compute.executors``), bounds
the number of plans in flight (beyond it: :class:`PoolBusy`, answered 503 + Retry-After) and enforces a wall
deadline. Workers keep parsed scenarios by content hash and are warmed at start (numba cache load, ~0.5 s each).
"""

from __future__ import annotations

import asyncio
import multiprocessing
from collections import OrderedDict
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from msf_gcs.plan_file import plan_to_dict
from planners import Scenario, load_scenario, plan

__all__ = [
    "PlanJob",
    "PlanOutcome",
    "PlanningPool",
    "PoolBusy",
    "PoolTimeout",
    "process_executor",
    "run_plan_job",
    "warm_worker",
]

_WARM_SCENARIO: dict[str, Any] = {
    "format": "msf-scenario/1",
    "name": "warm-up",
    "bounds": {"min": [0, 0, 0], "max": [8, 8, 4]},
    "start": [1, 1, 1],
    "goal": [7, 7, 3],
    "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    "obstacles": [{"type": "box", "min": [3, 3, 0], "max": [5, 5, 4]}],
}
_CACHE_SIZE = 64
_scenarios: OrderedDict[str, Scenario] = OrderedDict()  # per worker process: parsed scenarios by sha256


@dataclass(frozen=True, kw_only=True)
class PlanJob:
    """One plan request as the worker sees it: the scenario's canonical JSON text and its hash."""

    scenario_sha256: str
    scenario_json: str
    planner: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class PlanOutcome:
    """The ``msf-plan/1`` document (without ``id``) and the status value."""

    document: dict[str, Any]
    status: str


class PoolBusy(Exception):  # noqa: N818 - a state, answered 503
    """Too many plans in flight; retry after ``retry_after_s``."""

    def __init__(self, in_flight: int, retry_after_s: int = 1) -> None:
        super().__init__(f"{in_flight} plans in flight")
        self.in_flight = in_flight
        self.retry_after_s = retry_after_s


class PoolTimeout(Exception):  # noqa: N818 - a state, answered 503
    """A plan missed its wall deadline (the worker finishes it in the background)."""


def _scenario(sha256: str, text: str) -> Scenario:
    import json

    found = _scenarios.get(sha256)
    if found is None:
        found = load_scenario(json.loads(text))
        _scenarios[sha256] = found
        while len(_scenarios) > _CACHE_SIZE:
            _scenarios.popitem(last=False)
    else:
        _scenarios.move_to_end(sha256)
    return found


def run_plan_job(job: PlanJob) -> PlanOutcome:
    """Plan in the worker (pure apart from the worker's scenario cache)."""
    scenario = _scenario(job.scenario_sha256, job.scenario_json)
    result = plan(scenario, job.planner, **job.params)
    return PlanOutcome(document=plan_to_dict(result, scenario, job.params), status=result.status.value)


def warm_worker() -> None:
    """Process-pool initializer: load the numba kernels from their cache by planning a tiny scenario."""
    plan(load_scenario(_WARM_SCENARIO), "msf-mtpo")


def _ping() -> bool:
    return True


def process_executor(workers: int) -> ProcessPoolExecutor:
    """The local pool: ``workers`` spawned processes, each warmed by :func:`warm_worker`."""
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=warm_worker
    )


class PlanningPool:
    """Bounded, deadline-checked planning on ``executor`` (which the pool owns and shuts down)."""

    def __init__(self, executor: Executor, *, workers: int, queue_bound: int, timeout_s: float = 10.0) -> None:
        if workers < 1 or queue_bound < 0:
            raise ValueError(f"workers must be >= 1 and queue_bound >= 0, got {workers}, {queue_bound}")
        self._executor = executor
        self.workers = workers
        self.queue_bound = queue_bound
        self.timeout_s = timeout_s
        self.in_flight = 0
        self.ready = False
        self.completed = 0
        self.rejected = 0

    @property
    def capacity(self) -> int:
        return self.workers + self.queue_bound

    async def warm(self) -> None:
        """Start every worker and wait until each ran its initializer (``/readyz`` waits for this)."""
        futures = [asyncio.wrap_future(self._executor.submit(_ping)) for _ in range(self.workers)]
        await asyncio.gather(*futures)
        self.ready = True

    async def plan(self, job: PlanJob) -> PlanOutcome:
        """Plan ``job`` in a worker; raises :class:`PoolBusy` at capacity, :class:`PoolTimeout` past the deadline."""
        if self.in_flight >= self.capacity:
            self.rejected += 1
            raise PoolBusy(self.in_flight)
        self.in_flight += 1
        try:
            future = asyncio.wrap_future(self._executor.submit(run_plan_job, job))
            try:
                outcome = await asyncio.wait_for(future, self.timeout_s)
            except TimeoutError:
                raise PoolTimeout(f"no plan within {self.timeout_s:g} s") from None
            self.completed += 1
            return outcome
        finally:
            self.in_flight -= 1

    def shutdown(self) -> None:
        self.ready = False
        self._executor.shutdown(wait=True, cancel_futures=True)
