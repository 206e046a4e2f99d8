"""The service under planning load (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.serve_load

A: 16 concurrent clients x 50 ``POST /v1/plans`` (paper-map4, by id; default queue bound) while a 10 ms ticker runs
on the service's event loop and a client reads the vehicle telemetry WebSocket at 20 Hz (embedded simulator).
B: 64 concurrent clients x 10 plans with a queue bound of 4: overload must be 503 + Retry-After, never a timeout or a
500. C: an ``offboard-apf`` flight of paper-dynamic (simulator in real time) while 16 clients plan paper-map4 as in A
for as long as the vehicle follows the path: the flight's 20 Hz setpoint stream (its rate, longest gap, gaps over
three periods, on the vehicle's clock), its outcome, and the event-loop lag meanwhile (``--only-c``: just C). The
service (with its ticker and the simulator) runs in a process of its own, the clients in this one; both share the
machine's 2 cores with the 2 planning workers. Writes ``serve_load.json`` and ``serve_load.png``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import websockets

from msf_gcs.api import create_app
from msf_gcs.api.server import ServiceThread
from msf_gcs.embedded_sim import EmbeddedSim
from msf_gcs.settings import Settings

REPO = Path(__file__).resolve().parents[1]


class LoopProbe:
    """ASGI wrapper that starts a 10 ms ticker on the server's event loop and records how late each tick is."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self.lags_ms: list[float] = []
        self.recording = threading.Event()
        self._task: asyncio.Task[None] | None = None

    async def _tick(self) -> None:
        while True:
            due = time.perf_counter() + 0.010
            await asyncio.sleep(0.010)
            if self.recording.is_set():
                self.lags_ms.append((time.perf_counter() - due) * 1e3)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "lifespan" and self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._tick())
        await self.app(scope, receive, send)


async def _clients(base: str, scenario_id: str, clients: int, per_client: int) -> dict[str, Any]:
    statuses: Counter[str] = Counter()
    latencies: list[float] = []
    retry_after_ok = True

    async def one(client: httpx.AsyncClient) -> None:
        nonlocal retry_after_ok
        for _ in range(per_client):
            started = time.perf_counter()
            try:
                response = await client.post("/v1/plans", json={"scenario_id": scenario_id})
            except httpx.TimeoutException:
                statuses["timeout"] += 1
                continue
            except httpx.TransportError as error:
                statuses[f"transport:{type(error).__name__}"] += 1
                continue
            latencies.append((time.perf_counter() - started) * 1e3)
            statuses[str(response.status_code)] += 1
            if response.status_code == 503 and not response.headers.get("retry-after"):
                retry_after_ok = False

    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=base, timeout=30, limits=limits) as client:
        started = time.perf_counter()
        await asyncio.gather(*(one(client) for _ in range(clients)))
        wall_s = time.perf_counter() - started
    return {
        "clients": clients,
        "per_client": per_client,
        "statuses": dict(statuses),
        "wall_s": round(wall_s, 2),
        "plans_per_s": round(statuses["201"] / wall_s, 1),
        "p50_ms": round(float(np.percentile(latencies, 50)), 1),
        "p99_ms": round(float(np.percentile(latencies, 99)), 1),
        "retry_after_on_every_503": retry_after_ok,
    }


async def _stream(base: str, sysid: int, stop: asyncio.Event) -> list[float]:
    arrivals: list[float] = []
    url = base.replace("http://", "ws://") + f"/v1/vehicles/{sysid}/telemetry/ws?rate_hz=20"
    async with websockets.connect(url) as socket:
        while not stop.is_set():
            await socket.recv()
            arrivals.append(time.perf_counter())
    return arrivals


def _serve(
    folder: str, queue_bound: int, with_sim: bool, ready: Any, stop: Any, results: Any, scenario: str = "paper-map4"
) -> None:
    """The service process: simulator (optional) and the service with the loop probe; reports its URL, records
    tick lags while the file ``record`` exists in ``folder``, and sends them back when told to stop."""
    import contextlib

    with contextlib.ExitStack() as stack:
        vehicles: tuple[str, ...] = ()
        if with_sim:
            vehicles = (stack.enter_context(EmbeddedSim(REPO / "scenarios" / f"{scenario}.json")).vehicle_url,)
        settings = Settings(
            db_url=f"sqlite:///{folder}/load-{queue_bound}.db",
            workers=2,
            queue_bound=queue_bound,
            vehicles=vehicles,
            rate_per_s=1e6,
            rate_burst=10**6,
        )
        probe = LoopProbe(create_app(settings))
        with ServiceThread(probe) as base:
            ready.put(base)
            flag = Path(folder) / "record"
            while not stop.wait(0.05):
                if flag.exists():
                    probe.recording.set()
                else:
                    probe.recording.clear()
            results.put(probe.lags_ms)


class _Service:
    """``with _Service(folder, queue_bound, with_sim) as base``: the service in a spawned process."""

    def __init__(self, folder: str, queue_bound: int, with_sim: bool, scenario: str = "paper-map4") -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self.folder = folder
        self.ready, self.results, self.stop = context.Queue(), context.Queue(), context.Event()
        self.process = context.Process(
            target=_serve, args=(folder, queue_bound, with_sim, self.ready, self.stop, self.results, scenario)
        )

    def __enter__(self) -> str:
        self.process.start()
        base: str = self.ready.get(timeout=300)
        return base

    def record(self, on: bool) -> None:
        flag = Path(self.folder) / "record"
        if on:
            flag.touch()
        else:
            flag.unlink(missing_ok=True)

    def lags(self) -> list[float]:
        self.stop.set()
        lags: list[float] = self.results.get(timeout=120)
        return lags

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.process.join(timeout=120)
        if self.process.is_alive():
            self.process.terminate()


async def _phase_a(base: str, service: _Service, clients: int, per_client: int) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=base, timeout=30) as api:
        doc = json.loads((REPO / "scenarios" / "paper-map4.json").read_text())
        scenario_id = (await api.post("/v1/scenarios", json=doc)).json()["id"]
        for _ in range(4):
            await api.post("/v1/plans", json={"scenario_id": scenario_id})
        while not (await api.get("/v1/vehicles")).json()["items"]:
            await asyncio.sleep(0.1)
        sysid = (await api.get("/v1/vehicles")).json()["items"][0]["sysid"]
    stop = asyncio.Event()
    stream = asyncio.create_task(_stream(base, sysid, stop))
    await asyncio.sleep(1.0)
    service.record(True)
    await asyncio.sleep(0.2)
    result = await _clients(base, scenario_id, clients, per_client)
    service.record(False)
    stop.set()
    arrivals = await stream
    during = [t for t in arrivals if t >= arrivals[0] + 1.0]
    gaps_ms = np.diff(during) * 1e3
    lags = service.lags()
    result["loop_lag_ms"] = {
        "p50": round(float(np.percentile(lags, 50)), 2),
        "p99": round(float(np.percentile(lags, 99)), 2),
        "max": round(max(lags), 2),
        "ticks": len(lags),
    }
    result["stream_20hz"] = {
        "frames": len(during),
        "rate_hz": round((len(during) - 1) / (during[-1] - during[0]), 2),
        "gap_p99_ms": round(float(np.percentile(gaps_ms, 99)), 1),
    }
    return result


async def _phase_b(base: str, clients: int, per_client: int) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=base, timeout=30) as api:
        doc = json.loads((REPO / "scenarios" / "paper-map4.json").read_text())
        scenario_id = (await api.post("/v1/scenarios", json=doc)).json()["id"]
        for _ in range(4):
            await api.post("/v1/plans", json={"scenario_id": scenario_id})
    return await _clients(base, scenario_id, clients, per_client)


async def _phase_c(base: str, service: _Service, clients: int, per_client: int) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=base, timeout=60) as api:
        doc = json.loads((REPO / "scenarios" / "paper-map4.json").read_text())
        scenario_id = (await api.post("/v1/scenarios", json=doc)).json()["id"]
        for _ in range(4):
            await api.post("/v1/plans", json={"scenario_id": scenario_id})
        dynamic = json.loads((REPO / "scenarios" / "paper-dynamic.json").read_text())
        plan_id = (await api.post("/v1/plans", json={"scenario": dynamic})).json()["id"]
        while not (await api.get("/v1/vehicles")).json()["items"]:
            await asyncio.sleep(0.1)
        sysid = (await api.get("/v1/vehicles")).json()["items"][0]["sysid"]
        await asyncio.sleep(3.0)  # the vehicle's home position
        started = await api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan_id, "mode": "offboard-apf"})
        location = started.headers["location"]

        async def flight() -> dict[str, Any]:
            body: dict[str, Any] = (await api.get(location)).json()
            return body

        while (await flight())["summary"].get("progress", {}).get("phase") != "follow":
            await asyncio.sleep(0.1)
        service.record(True)
        rounds = []
        while (await flight())["summary"].get("progress", {}).get("phase") == "follow":
            rounds.append(await _clients(base, scenario_id, clients, per_client))
        service.record(False)
        while (body := await flight())["state"] not in ("landed", "failed", "aborted", "preempted"):
            await asyncio.sleep(0.2)
    lags = service.lags()
    summary = body["summary"]
    return {
        "flight": {
            "state": body["state"],
            "reason": summary.get("reason"),
            "setpoints": summary.get("setpoints"),
            "min_dynamic_m": summary.get("min_dynamic_m"),
            "replans": summary.get("replans"),
        },
        "plans_during_follow": sum(r["statuses"].get("201", 0) for r in rounds),
        "plans_per_s": round(sum(r["statuses"].get("201", 0) for r in rounds) / sum(r["wall_s"] for r in rounds), 1),
        "statuses": dict(sum((Counter(r["statuses"]) for r in rounds), Counter())),
        "loop_lag_ms": {
            "p50": round(float(np.percentile(lags, 50)), 2),
            "p99": round(float(np.percentile(lags, 99)), 2),
            "max": round(max(lags), 2),
            "ticks": len(lags),
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--only-c", action="store_true", help="only phase C (an offboard flight under load)")
    args = parser.parse_args()
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as folder:
        service = _Service(folder, 32, True, "paper-dynamic")
        with service as base:
            report["c"] = asyncio.run(_phase_c(base, service, 16, 10))
        print("C", json.dumps(report["c"]), flush=True)
    if args.only_c:
        return
    with tempfile.TemporaryDirectory() as folder:
        service = _Service(folder, 32, True)
        with service as base:
            report["a"] = asyncio.run(_phase_a(base, service, 16, 50))
        print("A", json.dumps(report["a"]), flush=True)
    with tempfile.TemporaryDirectory() as folder, _Service(folder, 4, False) as base:
        report["b"] = asyncio.run(_phase_b(base, 64, 10))
        print("B", json.dumps(report["b"]), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "serve_load.json").write_text(json.dumps(report, indent=1) + "\n")
    _figure(probe_lags=report, path=args.out / "serve_load.png")


def _figure(probe_lags: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = probe_lags["a"], probe_lags["b"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].bar(
        ["plans/s (16 clients)", "loop lag p99 ms", "20 Hz stream rate"],
        [a["plans_per_s"], a["loop_lag_ms"]["p99"], a["stream_20hz"]["rate_hz"]],
    )
    axes[0].set_title("A: 16 clients x 50 plans, paper-map4")
    labels = sorted(b["statuses"])
    axes[1].bar(labels, [b["statuses"][k] for k in labels])
    axes[1].set_title("B: 64 clients x 10 plans, queue bound 4 (answers by status)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
