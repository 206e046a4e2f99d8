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

import numpy as np
import pytest

from planners import load_scenario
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
