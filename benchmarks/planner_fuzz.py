"""Hostile scenarios into ``load_scenario`` and ``plan`` for a long time (run manually; the tests run a bounded
number, ``tests/planners/test_fuzz.py``).

    nice -n 10 .venv/bin/python -m benchmarks.planner_fuzz                 # 10 minutes
    nice -n 10 .venv/bin/python -m benchmarks.planner_fuzz --minutes 1
    nice -n 10 .venv/bin/python -m benchmarks.planner_fuzz --boundscheck    # the child under NUMBA_BOUNDSCHECK=1

The cases of ``tests/planners/fuzz.py`` (hypothesis: extreme finite floats, huge and tiny extents and
resolutions, zero-size shapes, obstacles over the start or the goal, thousands of obstacles, extreme vehicle
limits) go one by one to a long-lived child process that plans them with the planner's default lattice limits and
a 2 s budget, round after round with new random seeds. A crash (the child dies), a hang (no answer in 60 s), an
exception other than a ``ValueError``, or a refusal whose message is not one line starting with the field is a
finding. With ``--boundscheck`` the child compiles every kernel afresh with numba's bounds checking (a temporary
cache; minutes before the first case), so an index out of range is an ``IndexError`` finding. Prints progress
every 30 s and a final JSON line: cases tried, outcomes by status, the slowest case, findings (the target is 0)
and the first few of them.
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import tempfile
import time
from collections import Counter
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

from tests.planners.fuzz import BUDGET_S, FuzzWorker, hostile_scenarios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--boundscheck", action="store_true", help="run the child with NUMBA_BOUNDSCHECK=1")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": cache} if args.boundscheck else {}
        report = fuzz(args.minutes, FuzzWorker(timeout_s=60.0, env=env))
    report["boundscheck"] = args.boundscheck
    print(json.dumps(report), flush=True)


def fuzz(minutes: float, worker: FuzzWorker) -> dict[str, Any]:
    """Cases until ``minutes`` have passed; the report of the module docstring."""
    outcomes: Counter[str] = Counter()
    refusals: Counter[str] = Counter()
    findings: list[dict[str, Any]] = []
    slowest: dict[str, Any] = {"seconds": 0.0, "kind": ""}
    over_budget: list[float] = []
    over_stage: Counter[str] = Counter()  # the slowest stage of each case over the budget
    worker.run({"format": "msf-scenario/1"})  # start the child (and compile) before the clock runs
    deadline = time.monotonic() + minutes * 60
    next_report = time.monotonic() + 30

    def one(doc: dict[str, Any], planner: str) -> None:
        nonlocal next_report
        if time.monotonic() > deadline:
            return
        outcome = worker.run(doc, planner)
        outcomes[outcome.kind] += 1
        if outcome.kind == "refused":
            refusals[outcome.detail.partition(": ")[0].split("[")[0].split(".")[0]] += 1
        if outcome.seconds > slowest["seconds"]:
            slowest.update(seconds=round(outcome.seconds, 2), kind=outcome.kind, planner=planner,
                           case=json.dumps(doc)[:1500])  # fmt: skip
        if outcome.seconds > BUDGET_S + 1.0:
            over_budget.append(round(outcome.seconds, 2))
            over_stage[outcome.detail.split(" ")[0] if outcome.kind != "refused" else "load"] += 1
        if outcome.failed:
            findings.append({"outcome": outcome.kind, "detail": outcome.detail, "case": json.dumps(doc)[:2000]})
        if time.monotonic() > next_report:
            next_report = time.monotonic() + 30
            left = max(deadline - time.monotonic(), 0.0)
            tried = sum(outcomes.values())
            print(f"{tried} cases, {dict(outcomes)}, {len(findings)} findings, {left / 60:.1f} min left", flush=True)

    started = time.monotonic()
    try:
        for round_number in itertools.count():
            if time.monotonic() >= deadline:
                break
            frame = "sane" if round_number % 3 else "extreme"  # two sane rounds (which reach the planner) to one
            test = settings(max_examples=200, deadline=None, database=None, suppress_health_check=list(HealthCheck))(
                given(doc=hostile_scenarios(frame), planner=st.sampled_from(["msf-mtpo", "astar", "bidir-astar"]))(one)
            )
            hypothesis_seed(random.randrange(2**32))(test)()
    finally:
        worker.close()
    return {
        "minutes": round((time.monotonic() - started) / 60, 2),
        "cases": sum(outcomes.values()),
        "outcomes": dict(outcomes.most_common()),
        "refused_by_field": dict(refusals.most_common(12)),
        "slowest_case": slowest,
        "over_budget_by_1s": len(over_budget),
        "over_budget_seconds": sorted(over_budget)[-10:],
        "over_budget_slowest_stage": dict(over_stage),
        "child_restarts": worker.restarts,
        "findings": len(findings),
        "examples": findings[:5],
    }


if __name__ == "__main__":
    main()
