"""Running a comparison: the jobs of (map, method, seed), executed on any ``concurrent.futures.Executor``, each
result appended to ``runs.jsonl`` as it arrives, so that a half-finished directory resumes where it stopped.

A deterministic method runs once per map (``seed`` 0) and its time is the median of three runs; a stochastic one
runs once per seed. ``time_ms`` is wall time (inflated on a loaded machine); ``cpu_ms`` is the worker's CPU time for
the whole job, which sums to what the run would take on idle cores. Each job is a plain dict and each row a
JSON-ready dict, so jobs run the same in a local process pool and on a Dask cluster: only the timings differ.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, as_completed
from pathlib import Path
from typing import Any

from msf_gcs.compare.methods import METHODS
from msf_gcs.compare.metrics import run_row
from planners import Scenario, load_scenario

__all__ = ["RUNS_FILE", "key_of", "load_rows", "make_jobs", "run_job", "run_jobs", "warm_up"]

RUNS_FILE = "runs.jsonl"
_DETERMINISTIC_REPEATS = 3
_SCENARIOS: dict[str, Scenario] = {}


def make_jobs(maps: Sequence[Path], methods: Sequence[str], seeds: int, nfe: int) -> list[dict[str, Any]]:
    """Every (map, method, seed) to run, maps outermost, in the given orders."""
    jobs = []
    for path in maps:
        for name in methods:
            method = METHODS[name]
            count = seeds if method.stochastic else 1
            if method.max_seeds is not None:
                count = min(count, method.max_seeds)
            for seed in range(count):
                jobs.append({"map": path.stem, "file": str(path), "method": name, "seed": seed, "nfe": nfe})
    return jobs


def key_of(row: dict[str, Any]) -> tuple[str, str, int]:
    return row["map"], row["method"], int(row["seed"])


def _scenario(path: str) -> Scenario:
    if path not in _SCENARIOS:
        _SCENARIOS[path] = load_scenario(path)
    return _SCENARIOS[path]


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Run one job (in a worker) and return its row: the job's fields, the metrics and the path."""
    from msf_gcs.compare.methods import run_method

    scenario = _scenario(job["file"])
    method = METHODS[job["method"]]
    cpu = time.process_time()
    result = run_method(scenario, method, job["seed"], job["nfe"])
    time_ms = None
    if not method.stochastic:
        times = [result.timing_ms["total"]]
        times += [run_method(scenario, method, job["seed"], job["nfe"]).timing_ms["total"] for _ in range(2)]
        time_ms = statistics.median(times)
    row = {k: job[k] for k in ("map", "method", "seed", "nfe")}
    row.update({"group": method.group, "stochastic": method.stochastic, "reproducible": method.reproducible})
    row.update(run_row(result, time_ms=time_ms))
    row["cpu_ms"] = round((time.process_time() - cpu) * 1e3, 1)  # the job's CPU time, repeats included
    return row


def warm_up() -> None:
    """Worker initializer: load every planner's numba kernels (from their disk cache) before the timed jobs."""
    from msf_gcs import worlds
    from msf_gcs.compare.methods import methods_available, run_method

    scenario = load_scenario(worlds.u_trap())
    for method in methods_available().values():
        if not method.planner.startswith("ompl-"):
            run_method(scenario, method, 0, 200)


def load_rows(out_dir: Path) -> list[dict[str, Any]]:
    """The rows already in ``runs.jsonl`` (a line cut short by an interruption is dropped)."""
    path = out_dir / RUNS_FILE
    rows = []
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return rows


def run_jobs(
    jobs: Iterable[dict[str, Any]],
    executor: Executor,
    out_dir: Path,
    progress: Callable[[str], None],
) -> list[dict[str, Any]]:
    """Run the jobs not yet in ``out_dir/runs.jsonl``; append each row as it arrives; return all rows of the jobs."""
    jobs = list(jobs)
    done = {key_of(r): r for r in load_rows(out_dir)}
    todo = [j for j in jobs if key_of(j) not in done]
    if len(todo) < len(jobs):
        progress(f"resuming: {len(jobs) - len(todo)} of {len(jobs)} runs already in {out_dir / RUNS_FILE}")
    path = out_dir / RUNS_FILE
    _drop_partial_line(path)
    with path.open("a", encoding="utf-8") as sink:
        futures = [executor.submit(run_job, job) for job in todo]
        for count, future in enumerate(as_completed(futures), start=1):
            row = future.result()
            sink.write(json.dumps(row) + "\n")
            sink.flush()
            done[key_of(row)] = row
            length = "-" if row["length_m"] is None else f"{row['length_m']:.2f} m"
            progress(
                f"[{count}/{len(todo)}] {row['map']} {row['method']} seed {row['seed']}: {row['status']} "
                f"{length} {row['time_ms']:.0f} ms"
            )
    return [done[key_of(j)] for j in jobs]


def _drop_partial_line(path: Path) -> None:
    """Cut a last line without its newline (the run was interrupted while writing it)."""
    if not path.exists():
        return
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        path.write_text(text[: text.rfind("\n") + 1], encoding="utf-8")
