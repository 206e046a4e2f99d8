"""Re-plans off the control tick (``ApfAvoider(replans="thread" | "process")``) and the lockstep harness's
deterministic re-plans (``replans="sync"``, optionally applied after a fixed simulated latency).

Episode 6 of the CI subset (a blocking mover: one re-plan, ~2 s to fly in the lockstep harness) is flown with a
stand-in for ``planners.replan`` that holds the worker until the test lets it go, so the semantics are checked on
the simulated clock: the control ticks keep coming (the avoider brakes in REPLAN meanwhile), the result is
applied when it arrives, a failing or hung re-plan takes the avoider's failure path (HOLD, retried), and a late
result after the avoider moved on is dropped."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import wait
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import msf_gcs.flight.avoiders as avoiders
from msf_gcs.avoidbench import run_episode
from msf_gcs.flight import ApfAvoider, FlightConfig, FlightController, FlightPlan, fly_lockstep
from msf_gcs.flight.avoiders import AVOIDERS
from msf_gcs.plan_file import plan_to_dict
from msf_gcs.suite import load_manifest
from planners import ApfMode, load_scenario, plan
from planners.apf_replan import replan as real_replan
from sim import Autopilot, read_scenario

SUITE = Path(__file__).resolve().parents[1] / "fixtures" / "avoid-suite-100"
EPISODE = 6  # T6 blocking: the avoider re-plans once


@pytest.fixture(scope="module")
def episode() -> tuple[dict[str, Any], dict[str, Any]]:
    manifest = load_manifest(SUITE / "manifest.json")
    entry = next(e for e in manifest["episodes"] if e["index"] == EPISODE)
    assert entry["tier"] == "T6"
    return manifest, entry


@pytest.fixture(scope="module")
def flight_plan(episode: tuple[dict[str, Any], dict[str, Any]]) -> FlightPlan:
    manifest, entry = episode
    scenario = load_scenario(SUITE / entry["file"])
    document = plan_to_dict(plan(scenario), scenario, {})
    return FlightPlan.from_document(document, default_radius_m=float(manifest["default_radius_m"]))


def _fly(
    episode: tuple[dict[str, Any], dict[str, Any]],
    flight_plan: FlightPlan,
    avoider: ApfAvoider,
    observe: Callable[[Autopilot], bool] | None = None,
    drop_down: Callable[[Any, float], bool] | None = None,
    max_sim_s: float | None = None,
) -> FlightController:
    manifest, entry = episode
    limit = float(entry["certificate"]["time_limit_s"])
    config = FlightConfig(
        depart_s=float(manifest["depart_s"]),
        land=False,
        flight_timeout_s=limit,
        hold_timeout_s=20.0,
        quiet_streams=True,
    )
    controller = FlightController(flight_plan, avoider, config)
    try:
        fly_lockstep(
            read_scenario(SUITE / entry["file"]),
            controller,
            max_sim_s=max_sim_s or float(manifest["depart_s"]) + limit + 5.0,
            observe=observe,
            drop_down=drop_down,
        )
    finally:
        avoider.close()
    return controller


def _kinds(controller: FlightController) -> list[str]:
    return [e.detail.split(" ", 1)[0] for e in controller.events if e.kind == "avoider"]


def _comparable(row: dict[str, Any]) -> dict[str, Any]:
    """A benchmark row without its wall-clock figures."""
    return {k: v for k, v in row.items() if k not in ("wall_s", "replan_ms_max")}


# -- the lockstep harness: deterministic -------------------------------------------------------------------------


@pytest.mark.parametrize("latency_s", [0.0, 0.3], ids=["same-tick", "latency-0.3s"])
def test_avoid_bench_episode_is_reproducible(episode: tuple[dict[str, Any], dict[str, Any]], latency_s: float) -> None:
    manifest, entry = episode
    rows = [run_episode(SUITE, entry, manifest, "apf", replan_latency_s=latency_s, keep=True) for _ in range(2)]
    first, second = (_comparable(r.row) for r in rows)
    assert first == second
    assert first["outcome"] == "success" and first["replans"] >= 1
    stats = rows[0].controller.avoider.stats  # type: ignore[union-attr]
    period = 0.05
    assert all(latency_s - 1e-9 <= w <= latency_s + period + 1e-6 for w in stats.replan_wait_s), stats.replan_wait_s


def test_sync_latency_brakes_in_replan_until_the_result_is_due(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan
) -> None:
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replan_latency_s=0.5)
    modes: list[tuple[float, ApfMode, bool]] = []
    original = avoider.step

    def step(own: Any, tracks: Any, t_s: float) -> Any:
        result = original(own, tracks, t_s)
        modes.append((t_s, result.mode, avoider.replan_pending))
        return result

    avoider.step = step  # type: ignore[method-assign]
    controller = _fly(episode, flight_plan, avoider)
    assert controller.outcome is not None and controller.outcome.code == 0
    waiting = [mode for _, mode, pending in modes if pending]
    assert len(waiting) >= 10 and all(mode == ApfMode.REPLAN for mode in waiting[1:])  # braking while it waits
    assert avoider.stats.replan_wait_s[0] == pytest.approx(0.5, abs=0.05 + 1e-6)


# -- real time: a worker thread (or process) ---------------------------------------------------------------------


class _Gate:
    """A stand-in for ``planners.replan`` that blocks its worker until ``release``; ``fail_first`` raises on the
    first call instead of planning."""

    def __init__(self, *, fail_first: bool = False, hang_first: bool = False) -> None:
        self.released = threading.Event()
        self.calls = 0
        self.fail_first = fail_first
        self.hang_first = hang_first
        self.started = threading.Event()

    def __call__(self, scenario: Any, request: Any) -> Any:
        if request.reason == "warm-up":  # the worker's warm-up when it starts: not one of the flight's re-plans
            return real_replan(scenario, request)
        self.calls += 1
        call = self.calls
        self.started.set()
        if call == 1 and self.fail_first:
            raise RuntimeError("planner bug")
        if call == 1 and self.hang_first:
            self.released.wait(30.0)
            return None
        if not self.released.wait(30.0):
            raise TimeoutError("never released")
        return real_replan(scenario, request)


def test_thread_replan_keeps_ticking_and_applies_the_result(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = _Gate()
    monkeypatch.setattr(avoiders, "replan", gate)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread")
    seen: list[tuple[float, ApfMode, bool, float, float]] = []
    original = avoider.step

    def step(own: Any, tracks: Any, t_s: float) -> Any:
        started = time.perf_counter()
        result = original(own, tracks, t_s)
        speed = float(np.linalg.norm(result.command.vel_enu_mps))
        seen.append((t_s, result.mode, avoider.replan_pending, time.perf_counter() - started, speed))
        return result

    avoider.step = step  # type: ignore[method-assign]
    pending_since: dict[str, float] = {}

    def observe(ap: Autopilot) -> bool:
        if avoider.replan_pending and "t" not in pending_since:
            pending_since["t"] = ap.t_s
        if "t" in pending_since and ap.t_s >= pending_since["t"] + 1.0:
            gate.released.set()  # the planner "took" 1 s of flight time
        return False

    controller = _fly(episode, flight_plan, avoider, observe=observe)
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome
    waiting = [row for row in seen if row[2]]
    assert len(waiting) >= 19  # >= 1 s of 20 Hz ticks while the worker planned: the ticks never waited for it
    assert max(row[3] for row in waiting) < 0.25  # no tick blocked on the worker (generous for a loaded machine)
    assert all(row[1] == ApfMode.REPLAN for row in waiting[1:])  # braking in REPLAN meanwhile
    speeds = [row[4] for row in waiting]
    assert speeds[-1] <= speeds[0] + 1e-9 and speeds[-1] < 0.5  # it braked to (near) a stop
    kinds = _kinds(controller)
    assert kinds.count("replan_ok") >= 1 and "replan_failed" not in kinds
    assert avoider.stats.replan_wait_s[0] >= 1.0


def test_thread_replan_ready_early_waits_for_its_deadline(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    finished = threading.Event()

    def quick(scenario: Any, request: Any) -> Any:
        path = real_replan(scenario, request)
        if request.reason != "warm-up":
            finished.set()
        return path

    monkeypatch.setattr(avoiders, "replan", quick)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread", replan_latency_s=0.5)

    def observe(ap: Autopilot) -> bool:
        if avoider.replan_pending:
            finished.wait(30.0)  # the worker is done long before its deadline of simulated time
        return False

    controller = _fly(episode, flight_plan, avoider, observe=observe)
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome
    assert finished.is_set() and avoider.stats.replan_wait_s
    period = 0.05
    assert 0.5 - 1e-9 <= avoider.stats.replan_wait_s[0] <= 0.5 + period + 1e-6, avoider.stats.replan_wait_s


def test_thread_replan_failure_takes_the_failure_path_and_retries(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = _Gate(fail_first=True)
    gate.released.set()
    monkeypatch.setattr(avoiders, "replan", gate)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread")
    controller = _fly(episode, flight_plan, avoider)
    kinds = _kinds(controller)
    assert "replan_error" in kinds
    first_error = kinds.index("replan_error")
    assert kinds.index("replan_failed") > first_error
    assert any(e.detail.endswith("->hold") for e in controller.events if e.kind == "avoider")  # HOLD
    assert "replan_ok" in kinds[first_error:]  # retried from HOLD, and the retry worked
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome


def test_thread_replan_timeout_takes_the_failure_path_and_a_hung_worker_is_replaced(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = _Gate(hang_first=True)
    monkeypatch.setattr(avoiders, "replan", gate)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread", replan_timeout_s=1.0, replan_hung_s=0.3)
    hung = avoider._executor
    slept: list[bool] = []

    def observe(ap: Autopilot) -> bool:
        pending = avoider._pending
        if pending is not None and pending.timed_out and not slept:
            slept.append(True)
            time.sleep(0.4)  # past replan_hung_s of wall time, simulated time standing still
        if avoider._executor is not hung and pending is not None and pending.future is not None:
            gate.released.set()  # the fresh worker plans (and the hung first call returns: never looked at)
            wait([pending.future], timeout=30.0)  # simulated time stands still meanwhile
        return False

    try:
        controller = _fly(episode, flight_plan, avoider, observe=observe)
    finally:
        gate.released.set()
    kinds = _kinds(controller)
    assert "replan_timeout" in kinds
    timeout = kinds.index("replan_timeout")
    assert kinds.index("replan_failed") > timeout  # HOLD at the timeout, the request still running
    assert kinds.index("replan_hung") > timeout and "replan_ok" in kinds[kinds.index("replan_hung") :], kinds
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome


def test_a_result_after_the_avoider_moved_on_is_dropped(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The own state goes stale while the worker plans: HOLD (own state stale) within a tick; the result that
    arrives then is dropped (not applied to a vehicle that holds for another reason); telemetry back, it flies."""
    gate = _Gate()
    monkeypatch.setattr(avoiders, "replan", gate)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread")
    window = {"freeze": math.inf, "thaw": math.inf}

    def observe(ap: Autopilot) -> bool:
        if avoider.replan_pending and math.isinf(window["freeze"]):
            window["freeze"] = ap.t_s
        if avoider.state.hold_reason == "own state stale" and not gate.released.is_set():
            gate.released.set()
        if gate.released.is_set() and not avoider.replan_pending and math.isinf(window["thaw"]):
            window["thaw"] = ap.t_s  # the result came (and went) while holding: telemetry back
        return False

    def frozen(msg: Any, t: float) -> bool:
        return msg.get_type() == "LOCAL_POSITION_NED" and window["freeze"] <= t < window["thaw"]

    controller = _fly(episode, flight_plan, avoider, observe=observe, drop_down=frozen)
    kinds = _kinds(controller)
    assert "replan_dropped" in kinds and kinds.index("hold") < kinds.index("replan_dropped")
    hold = next(e for e in controller.events if e.kind == "avoider" and e.detail.startswith("hold"))
    assert "stale" in hold.detail  # within one tick of the own state going stale, a re-plan running meanwhile
    assert window["freeze"] + 0.5 <= hold.t_s <= window["freeze"] + 0.5 + 0.05 + 0.02 + 1e-6
    assert avoider.stats.replans_dropped >= 1
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome


@pytest.mark.timeout(120)
def test_process_replans_fly_the_episode(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan
) -> None:
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="process")
    controller = _fly(episode, flight_plan, avoider)
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome
    assert "replan_ok" in _kinds(controller) and avoider.stats.replan_wait_s


def test_invalid_replan_options_name_the_field(flight_plan: FlightPlan) -> None:
    with pytest.raises(ValueError, match="replans"):
        ApfAvoider(flight_plan, AVOIDERS["apf"], replans="fork")
    with pytest.raises(ValueError, match="--replan-latency"):
        ApfAvoider(flight_plan, AVOIDERS["apf"], replan_latency_s=-1.0)


@pytest.mark.timeout(120)
def test_a_dead_worker_process_is_replaced(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, caplog: pytest.LogCaptureFixture
) -> None:
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="process")
    executor = avoider._executor
    assert executor is not None
    for process in list(executor._processes.values()):  # type: ignore[attr-defined]
        process.kill()
        process.join(10.0)

    def observe(ap: Autopilot) -> bool:
        pending = avoider._pending
        if pending is not None and pending.future is not None:
            wait([pending.future], timeout=60.0)  # simulated time stands still while a (new) worker starts
        return False

    controller = _fly(episode, flight_plan, avoider, observe=observe)
    kinds = _kinds(controller)
    # the dead worker either answers the first request with an error (a failed re-plan: HOLD, retried) or is
    # found dead when the request is sent (a fresh worker takes it)
    assert "replan_error" in kinds or "re-plan worker lost" in caplog.text, kinds
    assert "replan_ok" in kinds and avoider._executor is not executor
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome


def test_a_slow_replan_holds_at_the_timeout_and_its_late_result_answers_the_hold(
    episode: tuple[dict[str, Any], dict[str, Any]], flight_plan: FlightPlan, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = _Gate()
    monkeypatch.setattr(avoiders, "replan", gate)
    avoider = ApfAvoider(flight_plan, AVOIDERS["apf"], replans="thread", replan_timeout_s=1.0)
    timed_out: dict[str, float] = {}

    def observe(ap: Autopilot) -> bool:
        if avoider.state.hold_reason == "replan failed" and "t" not in timed_out:
            timed_out["t"] = ap.t_s
        if "t" in timed_out and ap.t_s >= timed_out["t"] + 2.5 and not gate.released.is_set():
            gate.released.set()  # the slow re-plan answers 2.5 s into the HOLD (two retries were due meanwhile)
            pending = avoider._pending
            assert pending is not None and pending.future is not None
            wait([pending.future], timeout=30.0)
        return False

    controller = _fly(episode, flight_plan, avoider, observe=observe)
    kinds = _kinds(controller)
    timeout = kinds.index("replan_timeout")
    assert kinds.index("replan_failed") > timeout and "replan_busy" in kinds[timeout:]  # retries not sent again
    assert "replan_ok" in kinds[timeout:] and gate.calls == 1, kinds  # the one request answered them all
    assert controller.outcome is not None and controller.outcome.code == 0, controller.outcome
