"""The search kernels release the GIL: another Python thread keeps running while one searches.

A correctness-level signal, not a speed threshold: while a worker thread is inside a search that takes a few
hundred milliseconds, the main thread spins and records the longest pause between two of its iterations. A
kernel holding the GIL stops the main thread for the whole search (a pause as long as the search itself); a kernel
that releases it leaves only scheduling pauses. The wall-time effect (two plans in two threads against one after
the other) is a figure of ``msf-gcs bench``.
"""

from __future__ import annotations

import itertools
import threading
import time
from typing import Any

import numpy as np
import pytest

from planners import PlanStatus, Scenario, load_scenario, plan, search
from planners.search import SearchOutcome, SearchParams, grid_search
from planners.world import CollisionChecker, build_world


def _split_world() -> CollisionChecker:
    """An 80 x 80 x 20 m map cut in two by a wall: no path, so each search explores a whole half."""
    doc = {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [80, 80, 20]},
        "start": [5.0, 5.0, 5.0],
        "goal": [75.0, 75.0, 5.0],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
        "obstacles": [{"type": "box", "min": [39.0, -1.0, -1.0], "max": [41.0, 81.0, 21.0]}],
    }
    return CollisionChecker(build_world(load_scenario(doc)))


def _longest_pause_share(checker: CollisionChecker, params: SearchParams) -> float:
    """The main thread's longest pause while the worker searched, as a share of the search's duration."""
    start, goal = np.array([5.0, 5.0, 5.0]), np.array([75.0, 75.0, 5.0])
    window: list[float] = []
    outcome: list[SearchOutcome] = []

    def work() -> None:
        window.append(time.perf_counter())
        outcome.append(grid_search(checker, start, goal, params).outcome)
        window.append(time.perf_counter())

    worker = threading.Thread(target=work)
    stamps: list[float] = []
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    assert outcome == [SearchOutcome.NO_PATH]
    t0, t1 = window
    inside = [t0] + [t for t in stamps if t0 < t < t1] + [t1]
    return max(b - a for a, b in itertools.pairwise(inside)) / (t1 - t0)


@pytest.mark.parametrize("bidirectional", [False, True], ids=["astar", "bidirectional"])
def test_another_thread_runs_while_a_search_runs(bidirectional: bool) -> None:
    checker = _split_world()
    params = SearchParams(bidirectional=bidirectional)
    grid_search(checker, np.array([5.0, 5.0, 5.0]), np.array([75.0, 75.0, 5.0]), params)  # compile or load
    # Best of three: a busy machine can deschedule the main thread for a while, never for the whole search.
    shares = []
    for _ in range(3):
        shares.append(_longest_pause_share(checker, params))
        if shares[-1] < 0.5:
            break
    assert min(shares) < 0.5, f"the main thread stalled for {min(shares):.0%} of the search: GIL held"


def _gap_world() -> Scenario:
    """An 80 x 80 x 20 m map with a wall across it and a gap at its far end: the search explores most of the
    start's half before it finds the gap (a few tens of milliseconds)."""
    doc = {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [80, 80, 20]},
        "start": [5.0, 5.0, 5.0],
        "goal": [75.0, 5.0, 5.0],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
        "obstacles": [{"type": "box", "min": [39.0, -1.0, -1.0], "max": [41.0, 72.0, 21.0]}],
    }
    return load_scenario(doc)


def _kernel_intervals(
    scenario: Scenario, monkeypatch: pytest.MonkeyPatch
) -> tuple[list[Any], list[tuple[float, float]]]:
    """Two ``plan`` calls in two threads released at once; each thread's plans and the wall-clock interval of its
    search kernel (``search.bidirectional_kernel``, nogil), recorded around the call."""
    intervals: list[tuple[float, float]] = []
    from planners.bidirectional_kernel import bidirectional_kernel as kernel

    def timed(*args: Any) -> Any:
        t0 = time.perf_counter()
        out = kernel(*args)
        intervals.append((t0, time.perf_counter()))
        return out

    monkeypatch.setattr(search, "bidirectional_kernel", timed)
    barrier = threading.Barrier(2)
    results: list[Any] = []

    def job() -> None:
        barrier.wait()
        results.append(plan(scenario, "msf-mtpo"))

    threads = [threading.Thread(target=job) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    monkeypatch.setattr(search, "bidirectional_kernel", kernel)
    return results, intervals


def test_two_threads_planning_at_once_search_at_the_same_time(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two plans in two threads: their search kernels run at the same time (the intervals overlap, which a kernel
    holding the GIL makes impossible: the second thread could not even enter its call before the first returned),
    and both return the plan a single thread returns, node for node. Best of three: a busy machine may run the
    two threads one after the other by chance, never three times in a row."""
    scenario = _gap_world()
    alone = plan(scenario, "msf-mtpo")  # also compiles or loads the kernels
    assert alone.status is PlanStatus.EXACT
    overlaps = []
    for _ in range(3):
        results, intervals = _kernel_intervals(scenario, monkeypatch)
        assert len(results) == 2 and len(intervals) == 2
        for result in results:
            np.testing.assert_array_equal(result.stages["search"], alone.stages["search"])
            np.testing.assert_array_equal(result.path_enu_m, alone.path_enu_m)
        (a0, a1), (b0, b1) = intervals
        overlaps.append((min(a1, b1) - max(a0, b0)) / min(a1 - a0, b1 - b0))
        if overlaps[-1] > 0.0:
            break
    assert max(overlaps) > 0.0, f"the two searches never ran at once (overlaps {overlaps}): GIL held"


def test_two_threads_plan_in_less_wall_time_than_one_after_the_other() -> None:
    """Two plans of the gap world in two threads at once take less wall time than one after the other (median
    ratio of three paired rounds below 1, where two free cores give about 0.6). Skipped only where two cores are
    not free for the two threads (measured just before, while this process sleeps: the 1-minute load average
    counts the tests that ran before and skipped this test on every quiet run), where no overlap can show."""
    import statistics
    from concurrent.futures import ThreadPoolExecutor

    free = _idle_cores(0.5)
    if free < 1.5:
        pytest.skip(f"two cores are not free for two threads ({free:.2f} idle)")
    scenario = _gap_world()
    ratios = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda _: plan(scenario, "msf-mtpo"), range(2)))  # both workers warm
        for _ in range(3):
            t0 = time.perf_counter()
            plan(scenario, "msf-mtpo")
            plan(scenario, "msf-mtpo")
            t1 = time.perf_counter()
            list(pool.map(lambda _: plan(scenario, "msf-mtpo"), range(2)))
            t2 = time.perf_counter()
            ratios.append((t2 - t1) / (t1 - t0))
    assert statistics.median(ratios) < 1.0, f"two threads took {ratios} of the time one after the other took"


def _idle_cores(window_s: float) -> float:
    """Idle cores over ``window_s`` (``/proc/stat``; 0 where it cannot be read)."""
    import os

    def sample() -> tuple[int, int]:
        with open("/proc/stat") as stat:
            ticks = [int(x) for x in stat.readline().split()[1:]]
        return ticks[3] + ticks[4], sum(ticks)  # idle + iowait, all

    try:
        idle0, all0 = sample()
        time.sleep(window_s)
        idle1, all1 = sample()
    except (OSError, ValueError, IndexError):
        return 0.0
    return (os.cpu_count() or 1) * (idle1 - idle0) / max(1, all1 - all0)
