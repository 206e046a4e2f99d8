"""Planning benchmarks: cold and warm timings, expansions per second, a large map, and python-motion-planning.

Timings are wall-clock medians over repeated runs in one process (the machine is shared and noisy: compare
ratios measured side by side, not absolute numbers across runs); ``median_cpu_ms`` is the median of the planning
thread's CPU time, which a busy machine inflates less. ``cold`` is the first call in the process, which loads (or,
on a fresh checkout, compiles) the numba kernels; ``msf_gcs.bench_startup`` measures both cases in child
processes.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from msf_gcs.bench_startup import large_scenario
from planners import Scenario, load_scenario, plan

__all__ = ["BenchRow", "pmp_rows", "run_planning_bench"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class BenchRow:
    """One measured configuration."""

    case: str
    planner: str
    neighbourhood: int
    runs: int
    median_total_ms: float
    median_cpu_ms: float
    median_search_ms: float
    expansions: int
    length_m: float
    turning_points: int

    @property
    def expansions_per_s(self) -> float:
        return self.expansions / (self.median_search_ms / 1e3) if self.median_search_ms > 0 else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {**self.__dict__, "expansions_per_s": self.expansions_per_s}


def _measure(case: str, scenario: Scenario, planner: str, neighbourhood: int, runs: int) -> BenchRow:
    totals, cpus, searches = [], [], []
    result = None
    for _ in range(runs):
        cpu0 = time.thread_time()
        result = plan(scenario, planner, neighbourhood=neighbourhood)
        cpus.append((time.thread_time() - cpu0) * 1e3)
        totals.append(result.timing_ms["total"])
        searches.append(result.timing_ms.get("search", 0.0))
    if result is None or result.metrics is None:
        raise RuntimeError(f"{case}: {planner} found no path")
    return BenchRow(
        case=case,
        planner=planner,
        neighbourhood=neighbourhood,
        runs=runs,
        median_total_ms=statistics.median(totals),
        median_cpu_ms=statistics.median(cpus),
        median_search_ms=statistics.median(searches),
        expansions=result.expansions,
        length_m=result.metrics.length_m,
        turning_points=result.metrics.turning_points,
    )


def run_planning_bench(
    scenario_dir: Path, *, runs: int = 21, large_runs: int = 3, progress: Callable[[str], None] = print
) -> dict[str, Any]:
    """Cold and warm timings on paper maps 4-6 and on a 200 x 200 x 50 map with 8000 obstacles."""
    maps = {name: load_scenario(scenario_dir / f"{name}.json") for name in ("paper-map4", "paper-map5", "paper-map6")}
    t0 = time.perf_counter()
    first = plan(maps["paper-map4"], "msf-mtpo")
    cold_ms = (time.perf_counter() - t0) * 1e3
    progress(f"cold first call (loads or compiles the numba kernels): {cold_ms:.0f} ms, status {first.status.value}")
    rows: list[BenchRow] = []
    for name, scenario in maps.items():
        for planner in ("msf-mtpo", "astar", "bidir-astar"):
            for neighbourhood in (26, 98):
                plan(scenario, planner, neighbourhood=neighbourhood)  # warm-up
                row = _measure(name, scenario, planner, neighbourhood, runs)
                rows.append(row)
                progress(
                    f"{name} {planner:<11} {neighbourhood:>2} moves: median {row.median_total_ms:6.2f} ms total "
                    f"({row.median_cpu_ms:6.2f} ms CPU), "
                    f"search {row.median_search_ms:6.2f} ms, {row.expansions:6d} expansions "
                    f"({row.expansions_per_s / 1e6:.2f} M/s), length {row.length_m:.2f} m"
                )
    progress("building the 200 x 200 x 50 m map with 8000 obstacles ...")
    large = large_scenario(42)
    for neighbourhood in (26,):
        row = _measure("random-200x200x50-8000", large, "msf-mtpo", neighbourhood, large_runs)
        rows.append(row)
        progress(
            f"large map msf-mtpo {neighbourhood} moves: median {row.median_total_ms:.0f} ms total "
            f"({row.median_cpu_ms:.0f} ms CPU, search {row.median_search_ms:.0f} ms), "
            f"{row.expansions} expansions ({row.expansions_per_s / 1e6:.2f} M/s), length {row.length_m:.1f} m"
        )
    return {"cold_first_call_ms": cold_ms, "rows": [r.as_dict() for r in rows]}


def _pmp_clearance(scenario: Scenario, grid: Any, path: list[tuple[float, ...]]) -> float | None:
    """The exact clearance of a python-motion-planning path (cell centres joined by segments), by our checker."""
    from planners.world import CollisionChecker, build_world

    if len(path) < 2:
        return None
    world = np.asarray(grid.path_map_to_world(path), dtype=np.float64)
    distance, _, _ = CollisionChecker(build_world(scenario)).path_clearance(world)
    return distance


def _pmp_grid(scenario: Scenario) -> tuple[Any, tuple[int, int, int], tuple[int, int, int]]:
    """A python-motion-planning Grid whose cells (centres at (i + 0.5) * res) are obstacles when the cell centre
    is closer than r_safe to a true obstacle: the same clearance rule as ours, on cell centres."""
    import python_motion_planning as pmp

    from planners.world import CollisionChecker, build_world

    checker = CollisionChecker(build_world(scenario))
    low, high = np.asarray(scenario.bounds.min_enu_m), np.asarray(scenario.bounds.max_enu_m)
    res = scenario.resolution_m
    bounds = [[float(low[k]), float(high[k])] for k in range(3)]
    grid = pmp.Grid(bounds=bounds, resolution=res)
    shape = grid.shape
    axes = [low[k] + (np.arange(shape[k]) + 0.5) * res for k in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    blocked = ~checker.segments_free(centres, centres)
    type_map = np.zeros(shape, dtype=np.int8)
    type_map.reshape(-1)[blocked] = pmp.TYPES.OBSTACLE
    grid = pmp.Grid(bounds=bounds, resolution=res, type_map=type_map)
    start = tuple(int(v) for v in grid.world_to_map(tuple(scenario.start_enu_m)))
    goal = tuple(int(v) for v in grid.world_to_map(tuple(scenario.goal_enu_m)))
    return grid, start, goal  # type: ignore[return-value]


def _world_length(grid: Any, path: list[tuple[float, ...]]) -> float:
    world = np.asarray(grid.path_map_to_world(path), dtype=np.float64)
    return float(np.sum(np.linalg.norm(np.diff(world, axis=0), axis=1))) if len(world) > 1 else 0.0


def pmp_rows(scenario_dir: Path, *, pmp_runs: int = 3, progress: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """python-motion-planning's AStar and ThetaStar against ours on paper maps 4-6 (medians of ``pmp_runs`` runs:
    they take about a second each); ratios against our warm medians measured in the same process, just before.
    ``speedup`` compares like with like (their AStar with our plain A*, their ThetaStar with our pipeline);
    ``pipeline_speedup`` compares their AStar with our whole ``msf-mtpo`` pipeline. Their grid marks a cell
    blocked when its centre is within r_safe of an obstacle, and their line-of-sight test walks cells, so their
    paths' exact clearance (reported) can fall below r_safe where a segment cuts a corner between free cells."""
    import python_motion_planning as pmp

    rows = []
    warm_grid, warm_start, warm_goal = _pmp_grid(load_scenario(scenario_dir / "paper-map1.json"))
    for cls in (pmp.AStar, pmp.ThetaStar):  # their numba helpers compile on first use: not timed
        cls(map_=warm_grid, start=warm_start, goal=warm_goal).plan()
    for name in ("paper-map4", "paper-map5", "paper-map6"):
        scenario = load_scenario(scenario_dir / f"{name}.json")
        grid, start, goal = _pmp_grid(scenario)
        ours = {p: _measure(name, scenario, p, 26, 11) for p in ("astar", "msf-mtpo")}
        for label, cls, mine in (("AStar", pmp.AStar, "astar"), ("ThetaStar", pmp.ThetaStar, "msf-mtpo")):
            times = []
            for _ in range(pmp_runs):
                planner = cls(map_=grid, start=start, goal=goal)
                t0 = time.perf_counter()
                path, info = planner.plan()
                times.append((time.perf_counter() - t0) * 1e3)
            their_ms = statistics.median(times)
            row = {
                "map": name,
                "pmp_planner": label,
                "pmp_ms": their_ms,
                "pmp_success": bool(info["success"]),
                "pmp_length_m": _world_length(grid, path) if info["success"] else None,
                "pmp_min_clearance_m": _pmp_clearance(scenario, grid, path) if info["success"] else None,
                "ours_planner": mine,
                "ours_median_ms": ours[mine].median_total_ms,
                "ours_length_m": ours[mine].length_m,
                "speedup": their_ms / ours[mine].median_total_ms,
                "ours_pipeline_ms": ours["msf-mtpo"].median_total_ms,
                "pipeline_speedup": their_ms / ours["msf-mtpo"].median_total_ms,
            }
            rows.append(row)
            progress(
                f"{name} pmp {label:<9} {their_ms:8.0f} ms, length {row['pmp_length_m'] or float('nan'):.2f} m, "
                f"clearance {row['pmp_min_clearance_m'] or float('nan'):.3f} m | "
                f"ours {mine:<8} {row['ours_median_ms']:6.2f} ms, length {row['ours_length_m']:.2f} m | "
                f"{row['speedup']:.0f}x faster"
                + (f"; msf-mtpo pipeline {row['pipeline_speedup']:.0f}x faster" if label == "AStar" else "")
            )
    return rows
