"""Acceptance sweep of the planner: synthetic worlds x resolutions x pitch and turn limits x move sets.

Run from the repository root: ``.venv/bin/python -m benchmarks.planner_sweep``. For each case it plans with
``msf-mtpo`` and with the ``astar-greedy`` baseline and reports a case when the plan is not exact, does not end
exactly at start and goal, comes closer than r_safe - 1 cm to a true obstacle (python-fcl), breaks the pitch or
turn limit, or is more than 2 % longer than the baseline. Prints each problem case and a closing count.

Then the limit-bound battery (``msf_gcs.limit_worlds.limit_battery``, at 1 m and 0.5 m): for each case the plan
with and without the limit-aware stage (``limit_search``) and the reference search with the limits
(``tests.planners.limit_check.reference_finds``). It counts, for both, the cases with an ``exact`` status and a
violation (independent check) and the cases without an exact plan where the reference finds a flyable path
(the targets are 0 and 0). ``--limits-only`` runs the battery alone.
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from msf_gcs import limit_worlds, worlds
from planners import load_scenario, plan
from planners.pipeline import PlanStatus
from tests.planners.fcl_oracle import ObstacleField
from tests.planners.limit_check import flight_problems, reference_finds

GENERATORS: list[tuple[str, Callable[[int, float], dict[str, Any]]]] = [
    ("forest", lambda s, r: worlds.cylinder_forest(s, resolution_m=r)),
    ("city", lambda s, r: worlds.city_blocks(s, resolution_m=r)),
    ("window", lambda s, r: worlds.window_wall(resolution_m=r, window_m=1.6 + 0.2 * s)),
    ("u-trap", lambda s, r: worlds.u_trap(resolution_m=r)),
    ("climb", lambda s, r: worlds.climb_wall(resolution_m=r, max_pitch_deg=25.0 - 2 * s)),
]


def _problems(doc: dict[str, Any], neighbourhood: int) -> list[str]:
    scenario = load_scenario(doc)
    ours = plan(scenario, neighbourhood=neighbourhood)
    if ours.metrics is None:
        return [ours.status.value]
    base = plan(scenario, "astar-greedy", neighbourhood=neighbourhood)
    found = list(ours.violations)
    path = ours.path_enu_m
    if not (np.array_equal(path[0], scenario.start_enu_m) and np.array_equal(path[-1], scenario.goal_enu_m)):
        found.append("end points")
    clearance = ObstacleField(scenario.obstacles).polyline_clearance(path)
    if clearance < scenario.vehicle.r_safe_m - 0.01:
        found.append(f"fcl clearance {clearance:.3f} m")
    if base.metrics is not None and ours.metrics.length_m > 1.02 * base.metrics.length_m:
        found.append(f"{ours.metrics.length_m / base.metrics.length_m:.3f}x the baseline")
    return found


def limit_battery_counts() -> Counter[str]:
    """Plan every case of the limit-bound battery with and without the limit-aware stage; print each case."""
    counts: Counter[str] = Counter()
    for res, doc in ((r, d) for r in (1.0, 0.5) for d in limit_worlds.limit_battery(size="sweep", resolution_m=r)):
        scenario = load_scenario(doc)
        found = reference_finds(scenario)
        counts["cases"] += 1
        counts["reference finds a path"] += found
        row = [f"{doc['name']} res {res}", f"reference {'path' if found else 'none'}"]
        for tag, params in (("before", {"limit_search": False}), ("after", {})):
            t0 = time.perf_counter()
            result = plan(scenario, **params)
            ms = (time.perf_counter() - t0) * 1e3
            exact = result.status is PlanStatus.EXACT
            bad = exact and bool(flight_problems(scenario, result))
            missed = found and not exact
            counts[f"{tag}: exact"] += exact
            counts[f"{tag}: exact with a violation"] += bad
            counts[f"{tag}: not exact where the reference finds a path"] += missed
            row.append(
                f"{tag} {result.status.value}{' VIOLATION' if bad else ''}{' MISSED' if missed else ''} {ms:.0f} ms"
            )
        print(" | ".join(row), flush=True)
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limits-only", action="store_true", help="run the limit-bound battery alone")
    if not parser.parse_args().limits_only:
        acceptance_sweep()
    counts = limit_battery_counts()
    print("limit-bound battery: " + ", ".join(f"{k} {v}" for k, v in counts.items()))


def acceptance_sweep() -> None:
    cases = bad = 0
    for (name, make), seed, res, pitch, turn, moves in itertools.product(
        GENERATORS, range(3), (1.0, 0.5), (45.0, 30.0), (90.0, 60.0), (26, 98)
    ):
        doc = make(seed, res)
        if name != "climb":
            doc["vehicle"]["max_pitch_deg"] = pitch
        doc["vehicle"]["max_turn_deg"] = turn
        rng = np.random.default_rng(seed)
        doc["start"] = [v + float(rng.uniform(-0.3, 0.3)) for v in doc["start"]]
        cases += 1
        found = _problems(doc, moves)
        if found:
            bad += 1
            print(f"{name} seed {seed} res {res} pitch {doc['vehicle']['max_pitch_deg']} turn {turn} moves {moves}: "
                  f"{'; '.join(found)}", flush=True)  # fmt: skip
    print(f"{cases} cases, {bad} with problems")


if __name__ == "__main__":
    main()
