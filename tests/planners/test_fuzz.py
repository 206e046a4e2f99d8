"""Hostile scenarios through ``load_scenario`` and ``plan`` in a child process: a crash, a hang or an exception
other than a one-line field refusal fails the test with the case printed, without ending the test run (issue 13).

CI runs a bounded number of cases on the service's lattice limit (2e6 nodes); ``benchmarks/planner_fuzz.py``
runs for ten minutes and more on the planner's default limits.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.planners.fuzz import FuzzWorker, hostile_scenarios

LIMITS = {"max_lattice_nodes": 2_000_000, "max_lattice_bytes": 1024**3}


@pytest.fixture(scope="module")
def worker() -> Iterator[FuzzWorker]:
    fuzz = FuzzWorker(timeout_s=60.0)
    yield fuzz
    fuzz.close()


_SETTINGS = settings(
    max_examples=50,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
)


@_SETTINGS
@given(doc=hostile_scenarios("sane"), planner=st.sampled_from(["msf-mtpo", "astar"]))
def test_hostile_scenarios_in_a_sane_frame_are_planned_or_refused(
    worker: FuzzWorker, doc: dict[str, Any], planner: str
) -> None:
    outcome = worker.run(doc, planner, **LIMITS)
    assert not outcome.failed, f"{outcome}: {json.dumps(doc)[:3000]}"


@_SETTINGS
@given(doc=hostile_scenarios("extreme"), planner=st.sampled_from(["msf-mtpo", "astar"]))
def test_hostile_scenarios_at_extreme_magnitudes_are_planned_or_refused(
    worker: FuzzWorker, doc: dict[str, Any], planner: str
) -> None:
    outcome = worker.run(doc, planner, **LIMITS)
    assert not outcome.failed, f"{outcome}: {json.dumps(doc)[:3000]}"


def test_a_child_that_dies_is_a_crash_and_the_next_case_runs(worker: FuzzWorker) -> None:
    crashed = worker.send({"signal": int(signal.SIGSEGV)})
    assert (crashed.kind, crashed.detail, crashed.failed) == ("crash", "SIGSEGV", True)
    doc = {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [8, 8, 4]},
        "start": [1, 1, 1],
        "goal": [7, 7, 3],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    }
    assert worker.run(doc).kind == "exact"
    refused = worker.run({**doc, "resolution_m": -1})
    assert (refused.kind, refused.detail, refused.failed) == ("refused", "resolution_m: must be > 0, got -1", False)
