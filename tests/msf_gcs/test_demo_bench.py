"""The demo (``make demo``) and the planning benchmark produce their files and figures."""

from __future__ import annotations

import json
from pathlib import Path

from msf_gcs.bench import run_planning_bench
from msf_gcs.demo import run_demo
from planners import PIPELINES

REPO = Path(__file__).resolve().parents[2]


def test_demo_writes_plans_plots_and_summary(tmp_path: Path) -> None:
    lines: list[str] = []
    rows = run_demo(REPO / "scenarios", tmp_path, progress=lines.append, maps=("paper-map1", "paper-map2"))
    assert len(rows) == 2 * len(PIPELINES)
    assert lines[0].startswith("[1/2] paper-map1: msf-mtpo")
    for row in rows:
        stem = tmp_path / f"{row['map']}-{row['planner']}"
        assert json.loads(stem.with_suffix(".json").read_text())["status"] == "exact"
        assert stem.with_suffix(".png").stat().st_size > 20_000
    summary = (tmp_path / "summary.md").read_text()
    assert summary.count("\n") == 2 + len(rows)
    by_map: dict[str, float] = {}
    for row in rows:
        by_map[row["map"]] = by_map.get(row["map"], 0.0) + row["J"]
    assert all(abs(total - 1.0) < 1e-3 for total in by_map.values())  # eq. 42 shares sum to one per map


def test_planning_bench_reports_medians_and_expansion_rates() -> None:
    lines: list[str] = []
    report = run_planning_bench(REPO / "scenarios", runs=1, large_runs=1, progress=lines.append)
    assert report["cold_first_call_ms"] > 0
    rows = report["rows"]
    assert len(rows) == 3 * 3 * 2 + 1
    assert all(r["median_total_ms"] > 0 and r["expansions"] > 0 and r["expansions_per_s"] > 0 for r in rows)
    assert rows[-1]["case"] == "random-200x200x50-8000"
    assert any("large map" in line for line in lines)


def test_thread_figures_time_two_plans_both_ways() -> None:
    from msf_gcs.bench_startup import thread_figures
    from planners import load_scenario

    lines: list[str] = []
    report = thread_figures(load_scenario(REPO / "scenarios" / "paper-map1.json"), repeats=1, progress=lines.append)
    assert report["sequential_ms"] > 0 and report["threads_ms"] > 0
    assert report["ratio"] == report["threads_ms"] / report["sequential_ms"]
    assert lines and "two threads" in lines[0]
