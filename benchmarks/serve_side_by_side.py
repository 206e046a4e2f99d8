"""``POST /v1/plans`` of two checkouts side by side at the same machine moment (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.serve_side_by_side main=/tmp/main-tree branch=.
    nice -n 10 .venv/bin/python -m benchmarks.serve_side_by_side --requests 100 --maps paper-map4 a=DIR b=DIR:PYTHONPATH

Each ``NAME=DIR[:PYTHONPATH]`` is a source tree (``git archive REF | tar -x -C DIR``) served as ``msf-gcs serve`` in
its own process from that directory with this interpreter (2 warm workers, SQLite in a temporary folder); the
requests alternate between the services (A B, B A, ...) so that both see the same load on a shared machine. Per map
and service: the median latency, the median service share (latency less the ``timing_ms.total`` of the plan it
answered, measured in the worker) and the serve process's CPU time per request (user + system of its main process,
from ``/proc``; the workers are other processes). A ``PYTHONPATH`` entry can hide optional packages (a
``sitecustomize.py`` setting ``sys.modules["uvloop"] = None``) to serve as a checkout without them would.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from benchmarks.serve_latency import serve_process

REPO = Path(__file__).resolve().parents[1]
MAPS = [f"paper-map{i}" for i in range(1, 7)]


def _cpu_ms(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) * 1000.0 / os.sysconf("SC_CLK_TCK")


@dataclass
class _Service:
    name: str
    api: httpx.Client
    pid: int
    latencies: list[float] = field(default_factory=list)
    shares: list[float] = field(default_factory=list)


def run(trees: list[tuple[str, str, str]], maps: list[str], requests: int) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    with contextlib.ExitStack() as stack:
        services = []
        for name, tree, pythonpath in trees:
            folder = stack.enter_context(tempfile.TemporaryDirectory())
            base, pid = stack.enter_context(serve_process(folder, Path(tree), pythonpath))
            services.append(_Service(name, stack.enter_context(httpx.Client(base_url=base, timeout=60)), pid))
        for name in maps:
            doc = json.loads((REPO / "scenarios" / f"{name}.json").read_text())
            ids = [s.api.post("/v1/scenarios", json=doc).json()["id"] for s in services]
            for _ in range(5):
                for service, scenario_id in zip(services, ids, strict=True):
                    service.api.post("/v1/plans", json={"scenario_id": scenario_id})
            cpu = [_cpu_ms(s.pid) for s in services]
            for service in services:
                service.latencies, service.shares = [], []
            load = os.getloadavg()[0]
            for i in range(requests):
                pairs = list(zip(services, ids, strict=True))
                for service, scenario_id in pairs if i % 2 == 0 else pairs[::-1]:
                    started = time.perf_counter()
                    response = service.api.post("/v1/plans", json={"scenario_id": scenario_id})
                    latency = (time.perf_counter() - started) * 1e3
                    if response.status_code != 201:
                        raise RuntimeError(f"{service.name}: {response.status_code} {response.text[:200]}")
                    service.latencies.append(latency)
                    service.shares.append(latency - response.json()["timing_ms"]["total"])
            row: dict[str, object] = {"map": name, "load_1min": round(load, 2)}
            for service, before in zip(services, cpu, strict=True):
                row[service.name] = {
                    "p50_ms": round(statistics.median(service.latencies), 2),
                    "share_p50_ms": round(statistics.median(service.shares), 2),
                    "cpu_ms_per_request": round((_cpu_ms(service.pid) - before) / requests, 2),
                }
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("trees", nargs="+", metavar="NAME=DIR[:PYTHONPATH]")
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--maps", default=",".join(MAPS))
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    args = parser.parse_args()
    trees = []
    for spec in args.trees:
        name, _, rest = spec.partition("=")
        tree, _, pythonpath = rest.partition(":")
        trees.append((name, str(Path(tree).resolve()), pythonpath))
    rows = run(trees, args.maps.split(","), args.requests)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"rows": rows, "requests": args.requests}, indent=1) + "\n")


if __name__ == "__main__":
    main()
