"""How long a control loop waits while the avoider re-plans: in the tick (sync), in a worker thread, in a worker
process (run manually).

    nice -n 10 .venv/bin/python -m benchmarks.replan_worker --episodes 0,7,11 --period-ms 5

The re-plan requests of some episodes of the CI subset are captured from their lockstep flights, then replayed
one after the other against an asyncio ticker at ``--period-ms`` (5 ms: a 20 Hz stream at ``--speedup 10``)
that does what a control tick does between re-plans (a little numpy work). Reported per mode: the re-plans'
median duration, and the ticker's lateness while they run (median, 99th percentile and maximum of how late each
tick woke, and how many ticks were more than 3 periods late), beside the same ticker with no re-plan running.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import statistics
import time
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import msf_gcs.flight.avoiders as avoiders
from msf_gcs.avoidbench import run_episode
from msf_gcs.suite import load_manifest
from planners import Scenario
from planners import replan as planners_replan
from planners.apf import ReplanRequest

SUITE = Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "avoid-suite-100"


def capture(indices: list[int]) -> list[tuple[Scenario, ReplanRequest]]:
    manifest = load_manifest(SUITE / "manifest.json")
    captured: list[tuple[Scenario, ReplanRequest]] = []
    real = planners_replan

    def spy(scenario: Scenario, request: ReplanRequest) -> Any:
        captured.append((scenario, request))
        return real(scenario, request)

    avoiders.replan = spy  # type: ignore[attr-defined,assignment]
    try:
        for entry in manifest["episodes"]:
            if entry["index"] in indices:
                run_episode(SUITE, entry, manifest, "apf")
    finally:
        avoiders.replan = real  # type: ignore[attr-defined]
    return captured


async def _ticker(period_s: float, running: list[bool], late: list[float]) -> None:
    loop = asyncio.get_running_loop()
    due = loop.time() + period_s
    work = np.random.default_rng(0).normal(size=(50, 3))
    while running[0]:
        await asyncio.sleep(max(due - loop.time(), 0.0))
        late.append(loop.time() - due)
        np.linalg.norm(work - work.mean(axis=0), axis=1).min()  # a control tick's own work, roughly
        due += period_s
        if loop.time() > due + 3 * period_s:
            due = loop.time() + period_s  # as the streamer: catch up at most 3 periods, then restart the grid


async def _run(mode: str, jobs: list[tuple[Scenario, ReplanRequest]], period_s: float) -> dict[str, Any]:
    executor: Executor | None = None
    if mode == "thread":
        executor = ThreadPoolExecutor(max_workers=1)
    elif mode == "process":
        executor = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        executor.submit(avoiders._warm_worker).result()
    running: list[bool] = [True]
    late: list[float] = []
    ticker = asyncio.create_task(_ticker(period_s, running, late))
    durations: list[float] = []
    await asyncio.sleep(0.2)
    late.clear()
    started = time.perf_counter()
    for scenario, request in jobs:
        t0 = time.perf_counter()
        if mode == "idle":
            pass
        elif executor is None:
            avoiders._timed_replan(scenario, request)  # in the loop: the ticker waits
            await asyncio.sleep(0)
        else:
            future = asyncio.wrap_future(executor.submit(avoiders._timed_replan, scenario, request))
            await future
        durations.append((time.perf_counter() - t0) * 1e3)
        await asyncio.sleep(0.02)
    if mode == "idle":
        await asyncio.sleep(time.perf_counter() - started)
    running[0] = False
    await ticker
    if executor is not None:
        executor.shutdown()
    lateness = np.asarray(late) * 1e3
    return {
        "mode": mode,
        "replan_ms_median": round(statistics.median(durations), 1) if mode != "idle" else None,
        "ticks": len(lateness),
        "late_ms_median": round(float(np.median(lateness)), 2),
        "late_ms_p99": round(float(np.percentile(lateness, 99)), 2),
        "late_ms_max": round(float(lateness.max()), 2),
        "late_over_3_periods": int(np.sum(lateness > 3 * period_s * 1e3)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--episodes", default="0,7,11,12", help="episode indices whose re-plans are replayed")
    parser.add_argument("--period-ms", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=3, help="replay the captured re-plans this many times")
    args = parser.parse_args()
    jobs = capture([int(i) for i in args.episodes.split(",")]) * args.repeat
    print(f"{len(jobs)} re-plans replayed per mode, ticker period {args.period_ms:g} ms", flush=True)
    for mode in ("idle", "sync", "thread", "process"):
        print(asyncio.run(_run(mode, jobs, args.period_ms / 1e3)), flush=True)


if __name__ == "__main__":
    main()
