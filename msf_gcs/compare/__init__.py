"""``msf-gcs compare``: MSF-MTPO against the paper's eight baselines, variants, peers and ablations on any maps.

``run_comparison`` runs every (map, method, seed) on an executor (``msf_gcs.compute.make_executor``), resumes a
half-finished output directory, and writes ``runs.jsonl`` (one row per run, with its path), ``summary.md`` and the
pictures. The methods are in ``methods``, the metric function in ``metrics``, the statistics in ``stats``.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from msf_gcs.compare.methods import METHODS, methods_available
from msf_gcs.compare.report import analyse, summary_markdown
from msf_gcs.compare.runner import RUNS_FILE, make_jobs, run_jobs
from planners import load_scenario

__all__ = ["METHODS", "methods_available", "run_comparison"]

CONFIG_FILE = "config.json"


def _check_config(out_dir: Path, nfe: int) -> None:
    path = out_dir / CONFIG_FILE
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
        if old.get("nfe") != nfe and (out_dir / RUNS_FILE).exists():
            raise ValueError(f"--out: {out_dir} holds runs with --nfe {old.get('nfe')}; use another directory")


def run_comparison(
    maps: Sequence[Path],
    methods: Sequence[str],
    *,
    seeds: int,
    nfe: int,
    out_dir: Path,
    executor: Executor,
    progress: Callable[[str], None] = print,
    command: str = "",
    figures: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the comparison and write its files; return the analysis (``report.analyse``)."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"--methods: unknown method {unknown[0]!r} (known: {', '.join(METHODS)})")
    scenarios = {path.stem: load_scenario(path) for path in maps}
    if len(scenarios) < len(maps):
        raise ValueError("--maps: two maps share a file name; names must be unique")
    out_dir.mkdir(parents=True, exist_ok=True)
    _check_config(out_dir, nfe)
    config = {"maps": [str(p) for p in maps], "methods": list(methods), "seeds": seeds, "nfe": nfe}
    (out_dir / CONFIG_FILE).write_text(json.dumps(config, indent=1) + "\n", encoding="utf-8")
    jobs = make_jobs(maps, methods, seeds, nfe)
    progress(f"{len(jobs)} runs: {len(maps)} maps x {len(methods)} methods, {seeds} seeds, nfe {nfe}")
    started = time.perf_counter()
    rows = run_jobs(jobs, executor, out_dir, progress)
    wall_s = time.perf_counter() - started
    a = analyse(rows, list(scenarios), list(methods))
    header = {
        "command": command or "msf-gcs compare",
        "runs": len(rows),
        "seeds": seeds,
        "nfe": nfe,
        "wall_s": wall_s,
        "cpu_s": sum(float(r.get("cpu_ms") or 0.0) for r in rows) / 1e3,
        "machine": f"Python {platform.python_version()}, {os.cpu_count()} CPUs",
    }
    (out_dir / "summary.md").write_text(summary_markdown(a, header), encoding="utf-8")
    if figures:
        from msf_gcs.compare.figures import draw_all

        draw_all(a, scenarios, out_dir)
    progress(f"wrote {out_dir / 'summary.md'} and {out_dir / RUNS_FILE} ({wall_s:.0f} s)")
    return a
