"""Start-up and concurrency figures of the planner: the first plan of a fresh checkout (numba compiles and caches
the kernels), the first plan of a later process (the kernels load from that cache), and two threads planning at
once against one after the other (the kernels release the GIL).

The two start-up figures run in child processes that share an empty temporary ``NUMBA_CACHE_DIR``: the first
child finds no cache (a fresh checkout), the second finds the first one's.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from planners import Scenario, load_scenario, plan

__all__ = ["startup_figures", "thread_figures"]

_CHILD = """
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from planners import load_scenario, plan
t1, c1 = time.perf_counter(), time.process_time()
result = plan(load_scenario(sys.argv[1]), "msf-mtpo")
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({"import_s": t1 - t0, "first_plan_s": t2 - t1, "import_cpu_s": c1 - c0, "first_plan_cpu_s": c2 - c1,
                  "status": result.status.value}))
"""


def _child(scenario: Path, cache_dir: str) -> dict[str, Any]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(scenario)], env=env, capture_output=True, text=True, check=False
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"start-up child failed: {done.stderr.strip().splitlines()[-1:]}")
    figures: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    figures["process_s"] = wall
    return figures


def startup_figures(scenario: Path, *, progress: Callable[[str], None] = print) -> dict[str, Any]:
    """First plan of paper-map4 in a child process without a kernel cache, then in one with that cache."""
    with tempfile.TemporaryDirectory(prefix="msf-gcs-numba-") as cache_dir:
        fresh = _child(scenario, cache_dir)
        progress(
            f"fresh checkout (empty numba cache): first plan {fresh['first_plan_s']:.1f} s "
            f"({fresh['first_plan_cpu_s']:.1f} s CPU; import {fresh['import_s']:.2f} s, "
            f"whole process {fresh['process_s']:.1f} s)"
        )
        cached = _child(scenario, cache_dir)
        progress(
            f"cold process, cache present: first plan {cached['first_plan_s']:.2f} s "
            f"({cached['first_plan_cpu_s']:.2f} s CPU; import {cached['import_s']:.2f} s, "
            f"whole process {cached['process_s']:.2f} s)"
        )
    return {"fresh_checkout": fresh, "cold_with_cache": cached}


def _wall(job: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    job()
    return time.perf_counter() - t0


def thread_figures(
    scenario: Scenario,
    *,
    planner: str = "astar",
    case: str = "",
    repeats: int = 5,
    progress: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Wall time of two plans run one after the other (in this thread) and in two worker threads at once (a pool of
    two long-lived threads, as the service's workers are; warmed first), medians of ``repeats`` alternating
    rounds. A ratio near 0.5 needs two free cores; 1.0 means no overlap at all."""

    def one(_: object = None) -> object:
        return plan(scenario, planner)

    sequential, concurrent = [], []
    with ThreadPoolExecutor(max_workers=2, thread_name_prefix="bench-plan") as pool:
        list(pool.map(one, range(2)))  # both workers warm (and the pooled work arrays allocated)
        for _ in range(repeats):
            sequential.append(_wall(lambda: (one(), one())))
            concurrent.append(_wall(lambda: list(pool.map(one, range(2)))))
    seq, par = statistics.median(sequential), statistics.median(concurrent)
    name = f"{case} " if case else ""
    progress(
        f"{name}two {planner} plans: one after the other {seq * 1e3:.1f} ms, in two threads at once "
        f"{par * 1e3:.1f} ms (ratio {par / seq:.2f}; medians of {repeats})"
    )
    return {"case": case, "planner": planner, "sequential_ms": seq * 1e3, "threads_ms": par * 1e3, "ratio": par / seq}


def large_scenario(seed: int = 42) -> Scenario:
    """The benchmark's 200 x 200 x 50 m map with 8000 obstacles."""
    from msf_gcs import worlds

    return load_scenario(worlds.random_boxes(seed))
