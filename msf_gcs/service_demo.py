"""The main job end to end (``make demo``): the simulator and the service in this process, a plan of
``paper-dynamic`` through the REST API, a flight in mission mode, and the results in ``out/``.

Writes ``plan.json`` (the API's answer), ``plan.png`` (the three stages), ``flight.jsonl`` (the simulator's log),
``track.json`` (the service's 5 Hz track), ``flight.png`` (stages and flown track), ``summary.md``/``summary.json``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from msf_gcs.api import create_app
from msf_gcs.api.server import ServiceThread
from msf_gcs.embedded_sim import EmbeddedSim
from msf_gcs.plotting import plot_plan
from msf_gcs.settings import Settings
from planners import load_scenario

__all__ = ["run_service_demo"]


def _check(response: httpx.Response, expected: int) -> dict[str, Any]:
    if response.status_code != expected:
        raise RuntimeError(
            f"{response.request.method} {response.request.url.path}: {response.status_code} {response.text[:300]}"
        )
    body: dict[str, Any] = response.json()
    return body


def _wait(api: httpx.Client, url: str, base: str, progress: Callable[[str], None], timeout_s: float) -> dict[str, Any]:
    """Poll a flight until it ends, printing each new state."""
    seen, deadline = "", time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        flight = _check(api.get(url), 200)
        if flight["state"] != seen:
            seen = flight["state"]
            progress(f"  flight {seen}")
        if seen in ("landed", "aborted", "preempted", "failed"):
            return flight
        time.sleep(0.2)
    raise RuntimeError(f"the flight did not end within {timeout_s:g} s (state {seen})")


def run_service_demo(
    scenario_path: Path, out_dir: Path, *, speedup: float = 5.0, progress: Callable[[str], None] = print
) -> dict[str, Any]:
    """Plan and fly ``scenario_path`` through the service; returns the summary written to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    database = out_dir / "msf-gcs.db"
    for stale in (database, database.with_suffix(".db-wal"), database.with_suffix(".db-shm")):
        stale.unlink(missing_ok=True)
    scenario_doc = json.loads(scenario_path.read_text(encoding="utf-8"))
    scenario = load_scenario(scenario_doc)
    progress(f"[1/4] simulator on {scenario.name} ({speedup:g}x real time) and the service ...")
    with EmbeddedSim(scenario_path, speedup=speedup, log_path=out_dir / "flight.jsonl") as sim:
        settings = Settings(db_url=f"sqlite:///{database}", vehicles=(sim.vehicle_url,), link_time_scale=1 / speedup)
        with ServiceThread(create_app(settings)) as base, httpx.Client(base_url=base, timeout=30) as api:
            progress(f"      service at {base} (API docs {base}/docs)")
            deadline = time.monotonic() + 30
            while not api.get("/v1/vehicles").json()["items"]:
                if time.monotonic() > deadline:
                    raise RuntimeError("no vehicle heartbeat from the simulator")
                time.sleep(0.1)
            sysid = api.get("/v1/vehicles").json()["items"][0]["sysid"]
            progress("[2/4] POST /v1/plans (msf-mtpo) ...")
            started = time.perf_counter()
            plan_response = api.post("/v1/plans", json={"scenario": scenario_doc, "planner": "msf-mtpo"})
            plan_ms = (time.perf_counter() - started) * 1e3
            plan = _check(plan_response, 201)
            (out_dir / "plan.json").write_bytes(plan_response.content)
            stages = {k: np.asarray(plan["stages"][f"{k}_enu_m"]) for k in ("search", "pruned", "smoothed")}
            plot_plan(scenario, stages, out_dir / "plan.png", title=f"{scenario.name}: msf-mtpo via POST /v1/plans")
            m = plan["metrics"]
            progress(
                f"      plan {plan['id']}: {m['length_m']:.2f} m, {m['turning_points']} turning points, "
                f"{plan['timing_ms']['total']:.1f} ms planning, {plan_ms:.1f} ms round trip"
            )
            progress(f"      view: {base}/view/plans/{plan['id']}")
            apf = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan["id"], "mode": "offboard-apf"})
            progress("[3/4] POST /v1/flights (mission mode) ...")
            flight = _check(
                api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan["id"], "mode": "mission"}), 202
            )
            progress(f"      live view: {base}/view/flights/{flight['id']}")
            flight = _wait(api, f"/v1/flights/{flight['id']}", base, progress, timeout_s=600)
            track = _check(api.get(f"/v1/flights/{flight['id']}/track"), 200)
            events = _check(api.get("/v1/events", params={"limit": 1000}), 200)["items"]
    (out_dir / "track.json").write_text(json.dumps(track, indent=1) + "\n", encoding="utf-8")
    flown = np.asarray([[p["x_m"], p["y_m"], p["z_m"]] for p in track["points"]]).reshape(-1, 3)
    progress("[4/4] pictures and summary ...")
    plot_plan(
        scenario, {**stages, "flown": flown}, out_dir / "flight.png", title=f"{scenario.name}: flown in mission mode"
    )
    contacts = [
        e["payload"]["text"] for e in events if e["kind"] == "vehicle.statustext" and "ollision" in e["payload"]["text"]
    ]
    summary = {
        "scenario": scenario.name,
        "plan_id": plan["id"],
        "plan_status": plan["status"],
        "plan_length_m": m["length_m"],
        "plan_turning_points": m["turning_points"],
        "plan_min_clearance_m": m["min_clearance_m"],
        "planning_ms": plan["timing_ms"]["total"],
        "post_plans_round_trip_ms": round(plan_ms, 1),
        "flight_id": flight["id"],
        "flight_state": flight["state"],
        "flight_summary": flight["summary"],
        "track_points": len(track["points"]),
        "collision_warnings": contacts,
        "offboard_apf": f"{apf.status_code} {apf.json().get('detail', '')}",
        "events": len(events),
        "speedup": speedup,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    lines = ["| item | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in summary.items()]
    (out_dir / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return summary
