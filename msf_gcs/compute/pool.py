"""The planning pool: plans run in worker processes behind any ``concurrent.futures.Executor``.

numba's kernels hold the GIL (no ``nogil``), so a plan must never run on the event loop or in its thread pool: it
would stall every other request and the vehicle links. ``PlanningPool`` takes any ``Executor`` (the local process
pool of :func:`process_executor`, a :class:`~msf_gcs.compute.workers.WorkerPool` that the event loop talks to without
waking a thread, or a Dask ``Client.get_executor()`` from ``msf_gcs.compute.executors``), bounds
the number of plans in flight (beyond it: :class:`PoolBusy`, answered 503 + Retry-After) and enforces a wall
deadline. Workers keep parsed scenarios by content hash and are warmed at start (numba cache load, ~0.5 s each).
"""

from __future__ import annotations

import asyncio
import dataclasses
import gc
import json
from collections import OrderedDict
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

from msf_gcs.compute.workers import WorkerPool
from msf_gcs.plan_file import ScenarioText, plan_to_json
from msf_gcs.store import PlanDocument, canonical_json
from planners import PIPELINES, Scenario, load_scenario, plan

__all__ = [
    "NeedScenario",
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
_scenarios: OrderedDict[str, tuple[Scenario, ScenarioText]] = OrderedDict()
"""Per worker process, by sha256: the parsed scenario and its part of the plan document, encoded once."""


@dataclass(frozen=True, kw_only=True)
class PlanJob:
    """One plan request as the worker sees it: the scenario's hash, and its canonical JSON text unless the pool
    expects the worker to hold it already (``None``: the worker answers :class:`NeedScenario` if it does not)."""

    scenario_sha256: str
    scenario_json: str | None
    planner: str
    params: dict[str, Any] = field(default_factory=dict)
    budget_s: float | None = None
    """The plan's wall-clock budget (``PipelineParams.budget_s``): a plan over it ends ``budget_exhausted``."""
    max_lattice_nodes: int | None = None
    max_lattice_bytes: int | None = None
    plan_id: str = ""
    scenario_id: str = ""


@dataclass(frozen=True, kw_only=True)
class PlanOutcome:
    """The ``msf-plan/1`` document (without ``id``) as compact JSON text, serialised in the worker so that the
    service's event loop never encodes it, and the fields the service needs from it."""

    document_json: str
    status: str
    length_m: float | None
    total_ms: float
    violations: tuple[str, ...]

    def to_store(self, job: PlanJob) -> PlanDocument:
        """What ``Store.put_plan_document`` stores for this outcome of ``job``."""
        return PlanDocument(
            plan_id=job.plan_id,
            scenario_id=job.scenario_id,
            planner=job.planner,
            params_json=canonical_json(job.params),
            status=self.status,
            length_m=self.length_m,
            total_ms=self.total_ms,
            document_json=self.document_json,
        )


class NeedScenario(Exception):  # noqa: N818 - a request for the scenario text, not a failure
    """The worker has no scenario with this hash cached: the pool sends the job again with the text."""


class PoolBusy(Exception):  # noqa: N818 - a state, answered 503
    """Too many plans in flight; retry after ``retry_after_s``."""

    def __init__(self, in_flight: int, retry_after_s: int = 1) -> None:
        super().__init__(f"{in_flight} plans in flight")
        self.in_flight = in_flight
        self.retry_after_s = retry_after_s


class PoolTimeout(Exception):  # noqa: N818 - a state, answered 503
    """A plan missed its wall deadline (the worker finishes it in the background)."""


def _scenario(sha256: str, text: str | None) -> tuple[Scenario, ScenarioText]:
    found = _scenarios.get(sha256)
    if found is None:
        if text is None:
            raise NeedScenario(sha256)
        scenario = load_scenario(json.loads(text))
        found = _scenarios[sha256] = (scenario, ScenarioText.of(scenario))
        while len(_scenarios) > _CACHE_SIZE:
            _scenarios.popitem(last=False)
    else:
        _scenarios.move_to_end(sha256)
    return found


def run_plan_job(job: PlanJob) -> PlanOutcome:
    """Plan in the worker (pure apart from the worker's scenario cache)."""
    scenario, scenario_text = _scenario(job.scenario_sha256, job.scenario_json)
    limits = {
        name: value
        for name, value in (
            ("budget_s", job.budget_s),
            ("max_lattice_nodes", job.max_lattice_nodes),
            ("max_lattice_bytes", job.max_lattice_bytes),
        )
        if value is not None and job.planner in PIPELINES
    }
    result = plan(scenario, job.planner, **job.params, **limits)
    return PlanOutcome(
        document_json=plan_to_json(result, scenario_text, job.params),
        status=result.status.value,
        length_m=result.metrics.length_m if result.metrics else None,
        total_ms=round(float(result.timing_ms.get("total", 0.0)), 3),
        violations=tuple(result.violations),
    )


def warm_worker() -> None:
    """Process-pool initializer: load the numba kernels from their cache by planning a tiny scenario; then keep what
    start-up made (modules, kernels: it lives as long as the worker) out of the collector's later passes."""
    plan(load_scenario(_WARM_SCENARIO), "msf-mtpo")
    gc.freeze()


def _ping() -> bool:
    return True


def process_executor(workers: int) -> Executor:
    """The local pool: a :class:`WorkerPool` of ``workers`` spawned processes, each warmed by :func:`warm_worker`."""
    return WorkerPool(workers, initializer=warm_worker)


class PlanningPool:
    """Bounded, deadline-checked planning on ``executor`` (which the pool owns and shuts down)."""

    def __init__(
        self,
        executor: Executor,
        *,
        workers: int,
        queue_bound: int,
        timeout_s: float = 10.0,
    ) -> None:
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
        self._sent: dict[str, int] = {}  # scenario hash -> jobs sent with its text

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
            outcome = await asyncio.wait_for(self._run(job), self.timeout_s)
        except TimeoutError:
            raise PoolTimeout(f"no plan within {self.timeout_s:g} s") from None
        finally:
            self.in_flight -= 1
        self.completed += 1
        return outcome

    async def _run(self, job: PlanJob) -> PlanOutcome:
        """Send the scenario text with the first jobs of a hash (each worker caches it), then the hash alone; a
        worker without it asks (:class:`NeedScenario`) and gets the job again with the text."""
        text = job.scenario_json
        sent = self._sent.get(job.scenario_sha256, 0)
        lean = dataclasses.replace(job, scenario_json=None) if sent >= 2 * self.workers else job
        self._sent[job.scenario_sha256] = sent + 1
        if len(self._sent) > 4096:
            self._sent.clear()
        try:
            return await self._submit(lean)
        except NeedScenario:
            return await self._submit(dataclasses.replace(job, scenario_json=text))

    def _submit(self, job: PlanJob) -> asyncio.Future[PlanOutcome]:
        """On a :class:`WorkerPool` straight from the loop (no thread woken), else through ``Executor.submit``."""
        if isinstance(self._executor, WorkerPool):
            return self._executor.run(run_plan_job, job)
        return asyncio.wrap_future(self._executor.submit(run_plan_job, job))

    def shutdown(self) -> None:
        self.ready = False
        self._executor.shutdown(wait=True, cancel_futures=True)
