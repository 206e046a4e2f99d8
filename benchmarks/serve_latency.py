"""``POST /v1/plans`` latency per paper map (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.serve_latency              # 200 sequential requests per map
    nice -n 10 .venv/bin/python -m benchmarks.serve_latency --requests 50 --out out/bench

The service as it is deployed, ``msf-gcs serve`` in its own process on 127.0.0.1 (``--in-process``: uvicorn in a
thread of this process instead, sharing the client's interpreter lock), the planning pool of 2 warm worker
processes, one httpx client; requests by ``scenario_id``. Side by side, the planner's own warm median in this
process (``plan()`` directly, its ``timing_ms["total"]``), one plan after each request so that both sample the same
machine state on a shared machine; and per request the service's own share: the latency less the
``timing_ms.total`` of the plan it answered (measured in the worker). Writes ``serve_latency.json`` and
``serve_latency.png``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from msf_gcs.api import create_app
from msf_gcs.api.server import ServiceThread
from msf_gcs.settings import Settings
from planners import load_scenario, plan

REPO = Path(__file__).resolve().parents[1]
MAPS = [f"paper-map{i}" for i in range(1, 7)]


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


@contextlib.contextmanager
def serve_process(folder: str, tree: Path = REPO, pythonpath: str | None = None) -> Iterator[tuple[str, int]]:
    """``msf-gcs serve`` of the source tree ``tree`` (``pythonpath``: its import path, else the environment's) in a
    child process on a free loopback port; its base URL and pid once ``/readyz`` answers 200."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "MSF_GCS_RATE_PER_S": "1e6", "MSF_GCS_RATE_BURST": "1000000"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    argv = [sys.executable, "-m", "msf_gcs", "serve", "--http", f"127.0.0.1:{port}", "--workers", "2"]
    argv += ["--db", f"sqlite:///{folder}/bench.db"]
    child = subprocess.Popen(argv, env=env, cwd=tree, stdout=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180.0
        while True:
            if child.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"msf-gcs serve in {tree} did not become ready (exit {child.poll()})")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{base}/readyz", timeout=2).status_code == 200:
                    break
            time.sleep(0.2)
        yield base, child.pid
    finally:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(timeout=30)
        except subprocess.TimeoutExpired:
            child.kill()


@contextlib.contextmanager
def _service(folder: str, in_process: bool) -> Iterator[str]:
    if not in_process:
        with serve_process(folder) as (base, _):
            yield base
        return
    settings = Settings(db_url=f"sqlite:///{folder}/bench.db", workers=2, rate_per_s=1e6, rate_burst=10**6)
    with ServiceThread(create_app(settings)) as base:
        yield base


def run(requests: int, out: Path, in_process: bool = False) -> dict[str, Any]:
    rows = []
    with (
        tempfile.TemporaryDirectory() as folder,
        _service(folder, in_process) as base,
        httpx.Client(base_url=base, timeout=60) as api,
    ):
        for name in MAPS:
            doc = json.loads((REPO / "scenarios" / f"{name}.json").read_text())
            scenario_id = api.post("/v1/scenarios", json=doc).json()["id"]
            scenario = load_scenario(doc)
            for _ in range(5):
                api.post("/v1/plans", json={"scenario_id": scenario_id})  # both workers parse and cache it
                plan(scenario)
            latencies, planner_ms, service_ms, errors = [], [], [], 0
            for _ in range(requests):
                started = time.perf_counter()
                response = api.post("/v1/plans", json={"scenario_id": scenario_id})
                latencies.append((time.perf_counter() - started) * 1e3)
                errors += response.status_code != 201
                if response.status_code == 201:
                    service_ms.append(latencies[-1] - response.json()["timing_ms"]["total"])
                planner_ms.append(plan(scenario).timing_ms["total"])
            planner = statistics.median(planner_ms)
            row = {
                "map": name,
                "requests": requests,
                "errors": errors,
                "p50_ms": round(_percentile(latencies, 50), 2),
                "p99_ms": round(_percentile(latencies, 99), 2),
                "max_ms": round(max(latencies), 2),
                "planner_median_ms": round(planner, 2),
                "overhead_p50_ms": round(_percentile(latencies, 50) - planner, 2),
                "service_share_p50_ms": round(_percentile(service_ms, 50), 2) if service_ms else None,
            }
            rows.append(row)
            print(
                f"{name}: p50 {row['p50_ms']} ms, p99 {row['p99_ms']} ms, "
                f"planner median {row['planner_median_ms']} ms (p50 - planner {row['overhead_p50_ms']} ms; "
                f"latency - the plan's own total, median {row['service_share_p50_ms']} ms), errors {errors}",
                flush=True,
            )
    report = {"rows": rows, "workers": 2, "service": "in-process thread" if in_process else "msf-gcs serve process"}
    out.mkdir(parents=True, exist_ok=True)
    (out / "serve_latency.json").write_text(json.dumps(report, indent=1) + "\n")
    _figure(rows, out / "serve_latency.png")
    return report


def _figure(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.bar(x - 0.27, [r["planner_median_ms"] for r in rows], 0.27, label="planner median (in process)")
    ax.bar(x, [r["p50_ms"] for r in rows], 0.27, label="POST /v1/plans p50")
    ax.bar(x + 0.27, [r["p99_ms"] for r in rows], 0.27, label="POST /v1/plans p99")
    ax.axhline(60, color="tab:red", linestyle="--", linewidth=1, label="p99 target 60 ms")
    ax.set_xticks(x, [r["map"] for r in rows])
    ax.set_ylabel("ms")
    ax.set_title(f"POST /v1/plans, {rows[0]['requests']} sequential requests per map, 2 worker processes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--in-process", action="store_true", help="uvicorn in a thread of this process")
    args = parser.parse_args()
    run(args.requests, args.out, args.in_process)


if __name__ == "__main__":
    main()
