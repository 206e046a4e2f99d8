"""``msf-gcs compare``: the cost J over a compared set, the statistics, the sweep on a local pool and on Dask
(identical results), resuming a half-finished directory, and the command's files and errors."""

from __future__ import annotations

import json
import math
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import pytest

from msf_gcs.cli import main
from msf_gcs.compare import run_comparison
from msf_gcs.compare.runner import RUNS_FILE, make_jobs, run_job, run_jobs
from msf_gcs.compare.stats import holm, paper_j, reductions, representative, wilcoxon_vs, wilson
from msf_gcs.compute import make_executor

REPO = Path(__file__).resolve().parents[2]
MAP1 = REPO / "scenarios" / "paper-map1.json"
SMALL = ("msf-mtpo", "astar", "theta-star", "pso", "rrt-improved")


def _row(length: float, height: float, turn: float, clearance: float, **extra: Any) -> dict[str, Any]:
    return {"success": True, "length_m": length, "height_std_m": height, "total_turn_deg": turn,
            "min_clearance_m": clearance, "turning_points": 3, "max_vertex_turn_deg": 30.0, "max_pitch_deg": 10.0,
            "work": 1, **extra}  # fmt: skip


def test_paper_j_normalises_over_the_named_set_by_hand() -> None:
    # J1 10 / 30, J2 1 / 3, J3 90 / 270, J4 = 1/0.5 = 2 / 1/1 = 1: shares 1/4, 1/4, 1/4, 2/3 and 3/4, 3/4, 3/4, 1/3
    j = paper_j({"a": _row(10, 1, 90, 0.5), "b": _row(30, 3, 270, 1.0), "none": None})
    assert j["a"] == pytest.approx(0.25 * (0.25 + 0.25 + 0.25 + 2 / 3))
    assert j["b"] == pytest.approx(0.25 * (0.75 + 0.75 + 0.75 + 1 / 3))
    assert j["none"] is None
    # adding a method rescales every column: a's J changes though its path did not
    j3 = paper_j({"a": _row(10, 1, 90, 0.5), "b": _row(30, 3, 270, 1.0), "c": _row(10, 1, 90, 0.5)})
    assert j3["a"] == pytest.approx(0.25 * (0.2 + 0.2 + 0.2 + 0.4))


def test_wilson_holm_wilcoxon_and_reductions() -> None:
    lo, hi = wilson(0, 3)
    assert lo == 0.0 and hi == pytest.approx(0.5615, abs=1e-4)
    lo, hi = wilson(30, 30)
    assert hi == 1.0 and lo == pytest.approx(0.8865, abs=1e-4)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    rows = [{"success": True, "length_m": 30.0 + i, "seed": i} for i in range(10)]
    p = wilcoxon_vs(rows, 26.0, "length_m")
    assert p is not None and p < 0.01
    assert wilcoxon_vs(rows[:4], 26.0, "length_m") is None
    assert representative(rows) == rows[4]
    r = reductions({"m1": 4.0, "m2": 5.0}, {"m1": 8.0, "m2": 10.0, "m3": None})
    assert r == {"mean_pct": pytest.approx(50.0), "sum_pct": pytest.approx(50.0), "maps": 2}


def test_jobs_run_deterministic_methods_once_and_cap_long_ones() -> None:
    jobs = make_jobs([MAP1], ["msf-mtpo", "pso", "ompl-bit-star-10s"], seeds=7, nfe=100)
    counts = {m: sum(1 for j in jobs if j["method"] == m) for m in ("msf-mtpo", "pso", "ompl-bit-star-10s")}
    assert counts == {"msf-mtpo": 1, "pso": 7, "ompl-bit-star-10s": 5}


class _Serial(Executor):
    """Runs each job at once in this process and counts them."""

    def __init__(self) -> None:
        self.calls = 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        self.calls += 1
        future: Future[Any] = Future()
        future.set_result(fn(*args, **kwargs))
        return future


def _comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(({k: v for k, v in r.items() if k not in ("time_ms", "cpu_ms")} for r in rows), key=json.dumps)


def test_resume_runs_only_what_is_missing(tmp_path: Path) -> None:
    jobs = make_jobs([MAP1], list(SMALL), seeds=2, nfe=300)
    first = [run_job(j) for j in jobs[:3]]
    lines = [json.dumps(r) for r in first]
    (tmp_path / RUNS_FILE).write_text("\n".join(lines) + "\n" + lines[0][:40], encoding="utf-8")  # cut short
    executor, progress = _Serial(), []
    rows = run_jobs(jobs, executor, tmp_path, progress.append)
    assert executor.calls == len(jobs) - 3
    assert progress[0].startswith(f"resuming: 3 of {len(jobs)} runs")
    assert [r["method"] for r in rows] == [j["method"] for j in jobs]
    assert len((tmp_path / RUNS_FILE).read_text(encoding="utf-8").splitlines()) == len(jobs)
    again = _Serial()
    assert _comparable(run_jobs(jobs, again, tmp_path, progress.append)) == _comparable(rows) and again.calls == 0


def test_local_pool_and_dask_give_identical_results(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    jobs = make_jobs([MAP1], list(SMALL), seeds=2, nfe=300)
    (tmp_path / "local").mkdir()
    pool = make_executor(workers=1)
    try:
        local = run_jobs(jobs, pool, tmp_path / "local", lambda _: None)
    finally:
        pool.shutdown()
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        dask = make_executor(scheduler=cluster.scheduler_address)
        try:
            (tmp_path / "dask").mkdir()
            remote = run_jobs(jobs, dask, tmp_path / "dask", lambda _: None)
        finally:
            dask.shutdown()
    finally:
        cluster.close()
    assert len(local) == len(jobs) and _comparable(local) == _comparable(remote)
    assert any(r["success"] for r in local) and any(r["method"] == "pso" for r in local)


def test_comparison_writes_summary_and_pictures(tmp_path: Path) -> None:
    lines: list[str] = []
    run_comparison([MAP1], list(SMALL), seeds=2, nfe=300, out_dir=tmp_path, executor=_Serial(), progress=lines.append)
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    for text in ("## paper-map1", "| MSF-MTPO | paper | 1/1", "J paper-9", "## The paper's reduction sentence",
                 "| A* | 1 |", "92.53 %", "## Which of the paper's claims hold here", "Shorter than every baseline",
                 "## Wilcoxon", "## Ranks across maps"):  # fmt: skip
        assert text in summary
    for name in ("paths-paper-map1.png", "convergence-paper-map1.png", "box-length_m.png", "box-time_ms.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    rows = [json.loads(line) for line in (tmp_path / RUNS_FILE).read_text(encoding="utf-8").splitlines()]
    assert {r["method"] for r in rows} == set(SMALL)
    ours = next(r for r in rows if r["method"] == "msf-mtpo")
    assert ours["success"] and ours["tp15"] <= ours["tp5"] <= ours["tp0"] and len(ours["path"]) > 2
    pso = [r for r in rows if r["method"] == "pso"]
    assert all(r["work"] == 300 and r["convergence"][-1][0] == 300 for r in pso)
    assert lines[-1].startswith("wrote ")
    with pytest.raises(ValueError, match=r"--out: .* holds runs with --nfe 300"):
        run_comparison([MAP1], ["astar"], seeds=1, nfe=301, out_dir=tmp_path, executor=_Serial(), progress=print)


def test_cli_runs_a_sweep_and_reports_errors_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code = main(["compare", "--maps", str(MAP1), "--methods", "msf-mtpo,astar,ba", "--seeds", "2", "--nfe", "200",
                 "--workers", "1", "--no-figures", "--out", str(out)])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "4 runs: 1 maps x 3 methods" in printed and "[4/4]" in printed
    assert (out / "summary.md").exists() and not (out / "box-length_m.png").exists()
    for argv, message in (
        (["--maps", str(MAP1), "--methods", "nope", "--out", str(out)], "--methods: unknown method 'nope'"),
        (["--maps", str(tmp_path / "x.json"), "--out", str(out)], "--maps: no such file"),
        (["--maps", str(MAP1), "--seeds", "0", "--out", str(out)], "--seeds/--nfe/--workers: must be >= 1"),
    ):
        assert main(["compare", *argv]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


def test_cma_es_peer_is_reproducible_and_end_checked() -> None:
    pytest.importorskip("cma")
    from msf_gcs.compare.peers import available_peers
    from planners import load_scenario, plan_baseline

    scenario = load_scenario(MAP1)
    peer = available_peers()["cma-es"]
    a, b = (plan_baseline(scenario, "cma-es", peer, seed=5, nfe=400) for _ in range(2))
    assert a.expansions == 400 and (a.path_enu_m == b.path_enu_m).all()
    assert a.status.value in ("exact", "infeasible") and (a.status.value == "exact") == (a.violations == ())


def test_ompl_peer_plans_with_the_exact_validator() -> None:
    pytest.importorskip("ompl")
    from msf_gcs.compare.peers import ompl_baseline
    from planners import load_scenario, plan_baseline

    scenario = load_scenario(MAP1)
    result = plan_baseline(scenario, "ompl-rrt-star", ompl_baseline("RRTstar", 0.3))
    assert result.status.value in ("exact", "infeasible", "budget_exhausted")
    if result.metrics is not None:
        assert result.metrics.min_clearance_m >= scenario.vehicle.r_safe_m - 1e-9  # the exact validator held
        assert math.isclose(result.path_enu_m[0][0], 2.0) and result.expansions > 0
