"""The planning pool: plans run in worker processes behind any ``concurrent.futures.Executor``.

numba's kernels hold the GIL (no ``nogil``), so a plan must never run on the event loop or in its thread pool: it
would stall every other request and the vehicle links. ``PlanningPool`` takes any ``Executor`` (the local process
pool of :func:`process_executor`, a :class:`~msf_gcs.compute.workers.WorkerPool` that the event loop talks to without
waking a thread, or a Dask ``Client.get_executor()`` from ``msf_gcs.compute.executors``), bounds
the number of plans in flight (beyond it: :class:`PoolBusy`, answered 503 + Retry-After) and enforces a wall
deadline. Workers keep parsed scenarios by content hash and are warmed at start (numba cache load, ~0.5 s each).

Given the database URL (``store_url``: a SQLite file or a server, not an in-memory SQLite), a local
:class:`~msf_gcs.compute.workers.WorkerPool` worker also stores the plan it made, with its ``plan.stored`` event, in
its own connection and before it answers, so the answer is a stored plan: the service's event loop neither wakes a
thread for the write nor spends the write's CPU (0.2-0.4 ms per plan; see ``benchmarks/results/serve-latency``). Only
while it is the only plan in flight: two SQLite writers in different processes wait for each other in SQLite's busy
handler, which sleeps 1, 2, 5, 10 ms... (two processes storing map4 plans: a write's p90 went from 0.6 ms to 5-8 ms),
so under concurrency the service stores the plans in its threads, as it always did. A job too close to its deadline,
or a write that fails, is answered unstored and the service stores it as well.
"""

from __future__ import annotations

import asyncio
import dataclasses
import gc
import json
import logging
import os
import time
from collections import OrderedDict
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

from msf_gcs.compute.workers import WorkerPool
from msf_gcs.plan_file import ScenarioText, plan_to_json
from msf_gcs.store import EventRow, PlanDocument, Store, canonical_json, open_engine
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
_log = logging.getLogger(__name__)
_CACHE_SIZE = 64
_STORE_MARGIN_S = 1.0
"""A worker stores a plan only while at least this much of the job's deadline is left: a plan answered 503 for
being late must not be stored behind the caller's back (the service stores the ones a worker left)."""
_stores: dict[str, Store] = {}
"""Per worker process, by database URL: the store plans are written to (migrated by the service before)."""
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
    store_url: str | None = None
    """Where the worker stores the plan before it answers (``None``: the service stores it)."""
    store_by: float | None = None
    """``time.monotonic()`` (system-wide) after which the worker leaves the storing to the service."""


@dataclass(frozen=True, kw_only=True)
class PlanOutcome:
    """The ``msf-plan/1`` document (without ``id``) as compact JSON text, serialised in the worker so that the
    service's event loop never encodes it, and the fields the service needs from it."""

    document_json: str
    status: str
    length_m: float | None
    total_ms: float
    violations: tuple[str, ...]
    stored: tuple[str, EventRow] | None = None
    """What ``Store.put_plan_document`` returned when the worker stored the plan (``job.store_url``), else None."""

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
    outcome = PlanOutcome(
        document_json=plan_to_json(result, scenario_text, job.params),
        status=result.status.value,
        length_m=result.metrics.length_m if result.metrics else None,
        total_ms=round(float(result.timing_ms.get("total", 0.0)), 3),
        violations=tuple(result.violations),
    )
    if job.store_url is None or (job.store_by is not None and time.monotonic() > job.store_by):
        return outcome
    try:
        stored = worker_store(job.store_url).put_plan_document(outcome.to_store(job))
    except Exception:  # the service stores it (and answers the error, if the database is really down)
        _log.warning("a planning worker could not store plan %s; the service will", job.plan_id, exc_info=True)
        return outcome
    return dataclasses.replace(outcome, stored=stored)


def worker_store(url: str) -> Store:
    """This process's store on ``url`` (opened at first use, kept for the process's life)."""
    store = _stores.get(url)
    if store is None:
        store = _stores[url] = Store(open_engine(url))
    return store


def shared_store_url(engine: Any) -> str | None:
    """The URL another process can open ``engine``'s database with, or None for an in-memory SQLite database."""
    url = engine.url
    if url.get_backend_name() == "sqlite":
        database = url.database or ""
        if database in ("", ":memory:") or "mode=memory" in database or url.query.get("mode") == "memory":
            return None
        if not database.startswith("file:"):
            url = url.set(database=os.path.abspath(database))  # the same file whatever a worker's directory
    rendered: str = url.render_as_string(hide_password=False)
    return rendered


def _open_store(url: str) -> bool:
    """Warm-up job: open the worker's store and its first connection (not in the first plan's latency)."""
    return worker_store(url).ping()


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
        store_url: str | None = None,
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
        self.store_url = store_url if isinstance(executor, WorkerPool) else None
        """Where the workers store the plans they make (only local workers: see the module docstring)."""

    @property
    def capacity(self) -> int:
        return self.workers + self.queue_bound

    async def warm(self) -> None:
        """Start every worker and wait until each ran its initializer (``/readyz`` waits for this)."""
        ping = (_ping,) if self.store_url is None else (_open_store, self.store_url)
        futures = [asyncio.wrap_future(self._executor.submit(*ping)) for _ in range(self.workers)]
        await asyncio.gather(*futures)
        self.ready = True

    async def plan(self, job: PlanJob) -> PlanOutcome:
        """Plan ``job`` in a worker; raises :class:`PoolBusy` at capacity, :class:`PoolTimeout` past the deadline."""
        if self.in_flight >= self.capacity:
            self.rejected += 1
            raise PoolBusy(self.in_flight)
        self.in_flight += 1
        if self.store_url is not None and job.plan_id and job.scenario_id and self.in_flight == 1:
            store_by = time.monotonic() + self.timeout_s - _STORE_MARGIN_S
            job = dataclasses.replace(job, store_url=self.store_url, store_by=store_by)
        try:
            async with asyncio.timeout(self.timeout_s):  # on this task: no task per plan, as wait_for makes
                outcome = await self._run(job)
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
