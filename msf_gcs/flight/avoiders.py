"""The avoiders a flight can use: one interface over the APF variants (and ORCA-3D in the ``bench`` extra).

An avoider turns the own state and the ADS-B tracks into one setpoint per control tick (ENU, see
``planners.apf``) and runs its own re-plans. Registered names: ``apf`` (ours: velocity-aware repulsion, safety
shield, re-planning), ``position`` (the paper's APF, corrected per NOTES, with position-only repulsion and no
shield against movers or re-planning), ``none`` (pure pursuit of the global path: no avoidance at all), and
``orca`` (RVO2-3D, only when ``jt-pyrvo23d`` is installed; ``msf_gcs.flight.orca``).
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from msf_gcs.flight.plan import FlightPlan
from msf_gcs.limit_worlds import wall_climb
from planners import ApfCommand, ApfEvent, ApfMode, ApfParams, ApfWorld, OwnState, Tracks, load_scenario, replan
from planners import plan as plan_path
from planners.apf import ReplanRequest, initial_state, replanned, step
from planners.apf_kernels import warm_up
from planners.scenario import Scenario

__all__ = [
    "AVOIDERS",
    "REPLAN_MODES",
    "ApfAvoider",
    "Avoider",
    "AvoiderStats",
    "AvoiderStep",
    "available_avoiders",
    "count_events",
    "make_avoider",
]


log = logging.getLogger(__name__)
_replans_warm = False


def warm_replans() -> None:
    """Load the planner's kernels a re-plan may use beyond those of the flight's own plan, once per process: a
    re-plan whose path breaks the turn or climb limits goes through the turn-aware repair
    (``planners.turn_kernels``), which an ``exact`` plan of the flight may never have needed. One small limit-bound
    plan (a climb over a wall under 15 deg with 30 deg turns; ~40 ms once loaded)."""
    global _replans_warm
    if not _replans_warm:
        plan_path(load_scenario(wall_climb(height_m=9.0, gap_m=4.0, pitch_deg=15.0, turn_deg=30.0, resolution_m=2.0)))
        _replans_warm = True


@dataclass(frozen=True, kw_only=True, eq=False)
class AvoiderStep:
    command: ApfCommand
    mode: ApfMode
    events: tuple[ApfEvent, ...]


@dataclass
class AvoiderStats:
    replans: int = 0
    replans_failed: int = 0
    replan_ms: list[float] = field(default_factory=list)  # compute time of each re-plan (wall clock)
    replan_wait_s: list[float] = field(default_factory=list)  # request to applied result (vehicle time)
    replans_dropped: int = 0  # results not applied (superseded, or the avoider had moved on)
    stuck: int = 0
    oscillations: int = 0
    blocked: int = 0
    holds: int = 0
    shield: int = 0
    first_detection_s: float | None = None


class Avoider(Protocol):
    name: str
    stats: AvoiderStats

    def step(self, own: OwnState, tracks: Tracks, t_s: float) -> AvoiderStep: ...


REPLAN_MODES = ("sync", "thread", "process")


def _timed_replan(scenario: Scenario, request: ReplanRequest) -> tuple[npt.NDArray[np.float64] | None, float]:
    """``planners.replan`` and its duration in milliseconds (run in the worker)."""
    started = time.perf_counter()
    path = replan(scenario, request)
    return path, (time.perf_counter() - started) * 1e3


def _warm_worker(scenario: Scenario | None = None, request: ReplanRequest | None = None) -> None:
    """Load the numba kernels a re-plan uses (from their on-disk cache: up to seconds on a loaded machine), by one
    re-plan of the flight's own problem, so that the flight's first re-plan is as quick as the next ones."""
    warm_up()
    warm_replans()
    if scenario is not None and request is not None:
        try:
            replan(scenario, request)
        except Exception:  # only a warm-up: the real re-plans report their own failures
            log.warning("re-plan worker warm-up failed", exc_info=True)


def _watch_parent(parent_pid: int) -> None:
    """In a worker process: exit when the flight's process is gone (killed: no ``close``), never linger."""
    while os.getppid() == parent_pid:
        time.sleep(1.0)
    os._exit(0)


def _init_worker(parent_pid: int) -> None:
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="watch-parent", daemon=True).start()


@dataclass
class _Pending:
    requested_s: float
    future: Future[tuple[npt.NDArray[np.float64] | None, float]] | None = None  # thread/process
    path: npt.NDArray[np.float64] | None = None  # sync: computed at once, applied at ``due_s``
    ms: float = 0.0
    due_s: float = 0.0
    waited: bool = True  # the avoider has waited for it ever since (else its result is dropped)
    timed_out: bool = False  # past replan_timeout_s: the avoider HOLDs, the result may still come
    submitted_wall_s: float = field(default_factory=time.monotonic)


class ApfAvoider:
    """``planners.apf`` and its re-plans, run one of three ways (``replans``):

    * ``"sync"`` (default; the lockstep harness): the re-plan is computed at once in the control tick that asked
      for it, and applied ``replan_latency_s`` of **simulated** time later (the first tick at or after it; 0:
      in the same tick, as before). Deterministic: the same flight, run to run, whatever the machine's load.
    * ``"process"`` / ``"thread"`` (real-time flight: ``msf-gcs fly``, the service's offboard flights): the
      request goes to a worker (one spawned process, or one thread) and the control tick returns at once; the
      avoider keeps stepping (it brakes in REPLAN while it waits, or HOLDs, or keeps flying) and the result is
      applied in the first tick after it arrives, but not before ``replan_latency_s`` of vehicle time after the
      request (a deadline: a result ready early waits for it, so that the flight does not depend on how fast
      the machine was whenever the re-plan takes less than that). A process is the default for real time: parts
      of the planner hold the GIL (``benchmarks/replan_worker.py``: a 5 ms ticker was up to 550 ms late beside a
      re-plan thread, 20 ms beside a re-plan process, 14 ms with nothing running, on the loaded 2-core machine).

    Applying a result keeps the state machine's semantics: a result is applied only when the avoider has waited
    for it ever since the request (STUCK, REPLAN, or HOLD after a failed re-plan); a result arriving after the
    avoider moved on (own state stale, DONE, flying again) is dropped (``replan_dropped``) and its detectors ask
    again if they must; a request made then supersedes the running one (whose result is dropped). A retry from
    HOLD while the last request still runs (a re-plan slower than ``hold_retry_s``) is not sent again
    (``replan_busy``): the running one answers it. A re-plan that raises is a failed re-plan (``replanned(state,
    None)``: HOLD, retried); one that has not answered after ``replan_timeout_s`` of vehicle time too (HOLD),
    but it keeps running and its result, when it comes, answers the HOLD; a worker that has not answered after
    ``replan_hung_s`` of wall time is replaced (``replan_hung``), as is a worker process that died.
    """

    def __init__(
        self,
        plan: FlightPlan,
        params: ApfParams,
        name: str = "apf",
        *,
        replans: str = "sync",
        replan_latency_s: float = 0.0,
        replan_timeout_s: float = 5.0,
        replan_hung_s: float = 60.0,
    ) -> None:
        if replans not in REPLAN_MODES:
            raise ValueError(f"replans: must be one of {', '.join(REPLAN_MODES)}, got {replans!r}")
        if not (math.isfinite(replan_latency_s) and 0.0 <= replan_latency_s <= 10.0):
            raise ValueError(f"--replan-latency: must be in [0, 10] s, got {replan_latency_s:g}")
        if not replan_timeout_s > 0.0:
            raise ValueError(f"replan_timeout_s: must be > 0, got {replan_timeout_s!r}")
        self.name = name
        self.plan = plan
        self.params = params
        self.world = ApfWorld.from_scenario(plan.scenario)
        self.state = initial_state(plan.path_enu_m, plan.scenario.vehicle, params)
        self.stats = AvoiderStats()
        self.replans = replans
        self.replan_latency_s = replan_latency_s
        self.replan_timeout_s = replan_timeout_s
        self._pending: _Pending | None = None
        self._executor: Executor | None = None
        self.replan_hung_s = replan_hung_s
        warm_up()  # numba kernels loaded now, not in the first control tick
        if replans != "process" and params.replan:
            warm_replans()  # re-plans in this process: their kernels too
        if replans == "process" and params.replan:
            try:
                self._executor = self._make_executor(replans)
            except (BrokenExecutor, RuntimeError, OSError) as error:  # e.g. a main module without a __main__ guard
                log.warning("re-plan worker process did not start (%s): re-plans in a worker thread", error)
                self.replans = "thread"
        if self.replans == "thread" and params.replan:
            self._executor = self._make_executor("thread")

    def _make_executor(self, kind: str, *, wait: bool = True) -> Executor:
        executor: Executor
        if kind == "thread":
            executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="replan")
        else:
            # spawned, not forked (the parent runs threads: an event loop, the service)
            executor = ProcessPoolExecutor(
                max_workers=1,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(os.getpid(),),
            )
        # the worker's kernels load now (seconds: before the flight starts; ``wait=False`` in a control tick:
        # the next re-plan queues behind)
        path = np.asarray(self.plan.path_enu_m, dtype=np.float64)
        request = ReplanRequest(start_enu_m=path[0], goal_enu_m=path[-1], spheres=np.zeros((0, 4)), reason="warm-up")
        warm = executor.submit(_warm_worker, self.plan.scenario, request)
        if wait:
            warm.result()
        return executor

    @property
    def path_enu_m(self) -> npt.NDArray[np.float64]:
        """The path being followed (the plan's, or the last re-plan's)."""
        return np.asarray(self.state.guide.points_enu_m)

    @property
    def replan_pending(self) -> bool:
        return self._pending is not None

    def step(self, own: OwnState, tracks: Tracks, t_s: float) -> AvoiderStep:
        events: list[ApfEvent] = []
        self._collect(t_s, events)  # a re-plan that finished since the last tick: this tick follows it
        result = step(self.state, own, tracks, self.world, self.params, t_s)
        self.state = result.state
        events.extend(result.events)
        if self._pending is not None and not self._waiting():
            self._pending.waited = False  # the avoider moved on: that result will be dropped
        if result.replan is not None:
            if self._pending is not None and self._pending.waited:
                # a retry from HOLD while the last request still runs (a re-plan slower than hold_retry_s):
                # that one answers for both
                events.append(ApfEvent(t_s=t_s, kind="replan_busy", detail=f"{t_s - self._pending.requested_s:.1f} s"))
            else:
                self._submit(result.replan, t_s)
                self._collect(t_s, events)  # sync without latency: applied in this tick, as always
        self._count(events, t_s)
        return AvoiderStep(command=result.command, mode=self.state.mode, events=tuple(events))

    def close(self) -> None:
        """Stop the worker (a running re-plan is abandoned)."""
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        self._pending = None

    # -- re-plans ---------------------------------------------------------------------------------------------

    def _waiting(self) -> bool:
        """Whether the avoider waits for a re-plan (STUCK, REPLAN, or HOLD after a failed one)."""
        st = self.state
        return st.mode in (ApfMode.STUCK, ApfMode.REPLAN) or (
            st.mode == ApfMode.HOLD and st.hold_reason == "replan failed"
        )

    def _submit(self, request: ReplanRequest, t_s: float) -> None:
        if self._pending is not None and self._pending.future is not None:
            self._pending.future.cancel()  # superseded: its result would be dropped anyway
            self.stats.replans_dropped += 1
        pending = _Pending(requested_s=t_s)
        if self._executor is None:
            pending.path, pending.ms = _timed_replan(self.plan.scenario, request)
            pending.due_s = t_s + self.replan_latency_s
        else:
            try:
                pending.future = self._executor.submit(_timed_replan, self.plan.scenario, request)
            except (BrokenExecutor, RuntimeError):  # the worker process died: a fresh one (the request waits)
                log.warning("re-plan worker lost: starting another")
                self._executor = self._make_executor(self.replans, wait=False)
                pending.future = self._executor.submit(_timed_replan, self.plan.scenario, request)
        self._pending = pending

    def _collect(self, t_s: float, events: list[ApfEvent]) -> None:
        pending = self._pending
        if pending is None:
            return
        path: npt.NDArray[np.float64] | None
        if pending.future is None:
            if t_s + 1e-9 < pending.due_s:
                return
            path = pending.path
        elif pending.future.done():
            if t_s + 1e-9 < pending.requested_s + self.replan_latency_s:
                return  # ready early: applied at its deadline, as the lockstep harness applies it
            try:
                path, pending.ms = pending.future.result()
            except Exception as error:  # a planner bug is a failed re-plan (HOLD, retried), not a dead flight
                log.warning("re-plan failed: %s", error, exc_info=True)
                path = None
                events.append(ApfEvent(t_s=t_s, kind="replan_error", detail=str(error)[:200]))
        elif not pending.timed_out and t_s - pending.requested_s > self.replan_timeout_s:
            # Too slow for the flight: a failed re-plan now (HOLD at the stopping point), but the request keeps
            # running; its result still answers the HOLD's retries (``replan_busy``) if the avoider still waits.
            pending.timed_out = True
            events.append(ApfEvent(t_s=t_s, kind="replan_timeout", detail=f"{t_s - pending.requested_s:.1f} s"))
            if pending.waited and self._waiting():
                self.state, more = replanned(self.state, None, t_s, self.params)
                events.extend(more)
            return
        elif pending.timed_out and time.monotonic() - pending.submitted_wall_s > self.replan_hung_s:
            # hung (wall time: a loaded machine or a simulator at --speedup is not a hung worker): abandoned, a
            # fresh worker for the HOLD's next retry
            assert self._executor is not None
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = self._make_executor(self.replans, wait=False)
            self._pending = None
            self.stats.replans_dropped += 1
            events.append(ApfEvent(t_s=t_s, kind="replan_hung", detail=f"{self.replan_hung_s:g} s"))
            return
        else:
            return
        self._pending = None
        if path is not None or pending.ms > 0.0:  # a timed-out or failed worker has no duration to report
            self.stats.replan_ms.append(pending.ms)
        st = self.state
        if not (pending.waited and self._waiting()):
            self.stats.replans_dropped += 1
            events.append(ApfEvent(t_s=t_s, kind="replan_dropped", detail=f"mode {st.mode.value}"))
            return
        self.stats.replan_wait_s.append(t_s - pending.requested_s)
        self.state, more = replanned(st, path, t_s, self.params)
        events.extend(more)

    def _count(self, events: list[ApfEvent], t_s: float) -> None:
        count_events(self.stats, events, t_s)


_COUNTED = {
    "replan_request": "replans",
    "replan_failed": "replans_failed",
    "stuck": "stuck",
    "oscillation": "oscillations",
    "blocked": "blocked",
    "hold": "holds",
    "shield": "shield",
}


def count_events(stats: AvoiderStats, events: list[ApfEvent], t_s: float) -> None:
    """Add the avoider's events to its counters (and note the first stuck/oscillation/blocked detection)."""
    for event in events:
        name = _COUNTED.get(event.kind)
        if name is not None:
            setattr(stats, name, getattr(stats, name) + 1)
        if event.kind in ("stuck", "oscillation", "blocked") and stats.first_detection_s is None:
            stats.first_detection_s = t_s


AVOIDERS: dict[str, ApfParams] = {
    "apf": ApfParams(),
    "position": ApfParams(repulsion="position", shield_dynamic=False, replan=False, hurry_frac=0.0),
    "none": ApfParams(repulsion="none", shield_dynamic=False, replan=False, hurry_frac=0.0),
}


def _orca_factory() -> Callable[[FlightPlan], Avoider] | None:
    try:
        from msf_gcs.flight.orca import OrcaAvoider, orca_available
    except ImportError:
        return None
    return OrcaAvoider if orca_available() else None


def available_avoiders() -> list[str]:
    """The avoider names usable here (``orca`` only with ``jt-pyrvo23d`` installed)."""
    return [*AVOIDERS, *(["orca"] if _orca_factory() is not None else [])]


def make_avoider(
    name: str,
    plan: FlightPlan,
    params: ApfParams | None = None,
    *,
    replans: str = "sync",
    replan_latency_s: float = 0.0,
) -> Avoider:
    """An avoider by name; ``params`` overrides the APF variants' parameters; ``replans`` and
    ``replan_latency_s`` as ``ApfAvoider`` (``"thread"`` for real-time flight, ``"sync"`` in the lockstep
    harness). Raises ``ValueError`` naming it."""
    if name in AVOIDERS:
        return ApfAvoider(plan, params or AVOIDERS[name], name, replans=replans, replan_latency_s=replan_latency_s)
    if name == "orca":
        factory = _orca_factory()
        if factory is None:
            raise ValueError("--avoider orca: needs the 'bench' extra (jt-pyrvo23d), which is not installed")
        return factory(plan)
    raise ValueError(f"--avoider: unknown avoider {name!r} (known: {', '.join(sorted([*AVOIDERS, 'orca']))})")
