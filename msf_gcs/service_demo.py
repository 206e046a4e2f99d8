"""The main job end to end (``make demo``): the simulator and the service in this process, a plan of
``paper-dynamic`` through the REST API, then two flights of it through ``POST /v1/flights``: ``mission`` (the
uploaded mission, open loop among the movers) and ``offboard-apf`` (the APF avoider streaming setpoints against the
ADS-B tracks). Between the flights the simulator is restarted on the same port: the same vehicle, back at the start,
the movers back at their start too, so both flights meet the same traffic.

Writes to ``out_dir``: ``plan.json`` (the API's answer) and ``plan.png`` (the three stages); per flight
``flight-<mode>.json`` (the flight resource with its summary, its events and its 5 Hz track from the service),
``sim-<mode>.jsonl`` (the simulator's log: the vehicle's and the movers' true states) and ``flight-<mode>.png``
(the stages, the flown track and the movers' tracks); ``summary.md``/``summary.json`` (both flights side by side,
judged from the simulator's log, beside the paper's figures).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from msf_gcs.api import create_app
from msf_gcs.api.server import ServiceThread
from msf_gcs.embedded_sim import EmbeddedSim, free_udp_port
from msf_gcs.plotting import plot_plan
from msf_gcs.settings import Settings
from msf_gcs.sim_log import flight_truth, read_sim_log
from planners import Scenario, load_scenario

__all__ = ["MODES", "run_service_demo"]

MODES = ("mission", "offboard-apf")
ENDED = ("landed", "aborted", "preempted", "failed")
PAPER = {"flown_m": 29.6539, "min_dynamic_m": 1.25}  # the paper's Sec. 5 scene (its Table, as NOTES quotes it)
Progress = Callable[[str], None]


def _check(response: httpx.Response, expected: int) -> dict[str, Any]:
    if response.status_code != expected:
        raise RuntimeError(
            f"{response.request.method} {response.request.url.path}: {response.status_code} {response.text[:300]}"
        )
    body: dict[str, Any] = response.json()
    return body


def _wait_vehicle(api: httpx.Client, timeout_s: float = 30.0) -> int:
    """The vehicle's system id once it is connected, on the ground, disarmed and at the start (the local origin)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        items = api.get("/v1/vehicles").json()["items"]
        if items and items[0]["connected"] and not items[0]["armed"] and items[0]["home"]["lat_deg"] is not None:
            north, east, _ = items[0]["position"]["pos_ned_m"]
            if north is not None and math.hypot(north, east) < 0.5:
                sysid: int = items[0]["sysid"]
                return sysid
        time.sleep(0.1)
    raise RuntimeError("no vehicle at the start: no heartbeat (or no position) from the simulator")


def _wait_flight(api: httpx.Client, url: str, progress: Progress, timeout_s: float) -> dict[str, Any]:
    """Poll a flight until it ends, printing each new state."""
    seen, deadline = "", time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        flight = _check(api.get(url), 200)
        if flight["state"] != seen:
            seen = flight["state"]
            progress(f"      flight {seen}")
        if seen in ENDED:
            return flight
        time.sleep(0.2)
    raise RuntimeError(f"the flight did not end within {timeout_s:g} s (state {seen})")


def _fly(api: httpx.Client, base: str, sysid: int, plan_id: str, mode: str, progress: Progress) -> dict[str, Any]:
    """One flight through the API; returns the flight, its events and its track."""
    flight = _check(api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan_id, "mode": mode}), 202)
    progress(f"      live view: {base}/view/flights/{flight['id']}")
    flight = _wait_flight(api, f"/v1/flights/{flight['id']}", progress, timeout_s=600)
    time.sleep(0.6)  # the service records a few more points on the ground
    track = _check(api.get(f"/v1/flights/{flight['id']}/track"), 200)["points"]
    events = _check(api.get(f"/v1/flights/{flight['id']}/events", params={"limit": 1000}), 200)["items"]
    return {"flight": flight, "events": events, "track": track}


def _row(mode: str, record: dict[str, Any], truth: dict[str, Any], goal: Any) -> dict[str, Any]:
    flight, summary = record["flight"], record["flight"]["summary"]
    final = truth["final_enu_m"]
    events = truth["events"]
    return {
        "mode": mode,
        "state": flight["state"],
        "reason": summary.get("reason"),
        "flight_s": truth["duration_s"],
        "flown_m": truth["flown_m"],
        "path_flown_m": truth["path_flown_m"],
        "landed_from_goal_m": None if final is None else round(math.hypot(final[0] - goal[0], final[1] - goal[1]), 3),
        "min_dynamic_m": truth["min_dynamic_m"],
        "min_static_m": truth["min_static_m"],
        "collisions": events.get("collision", 0),
        "failsafes": events.get("failsafe", 0),
        "limit_clamps": events.get("limit_clamp", 0),
        "replans": summary.get("replans"),
        "setpoint_rate_hz": (summary.get("setpoints") or {}).get("rate_hz"),
        "track_points": len(record["track"]),
    }


def _markdown(meta: dict[str, Any], rows: list[dict[str, Any]]) -> str:
    lines = [f"# {meta['scenario']}: planned and flown through the service", ""]
    lines += [f"- {k}: {v}" for k, v in meta.items() if k != "flights"]
    columns = list(rows[0]) if rows else []
    lines += ["", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join("" if r[c] is None else str(r[c]) for c in columns) + " |" for r in rows]
    lines += ["", f"paper (Sec. 5, its own simulation): path flown {PAPER['flown_m']} m, "
              f"minimum distance to the movers {PAPER['min_dynamic_m']} m"]  # fmt: skip
    lines += ["", "From the simulator's log (true states, vehicle seconds, arming to disarming): flown_m is all of it, "
              "path_flown_m from leaving the start's vertical to reaching the goal's (no take-off climb, no landing "
              "descent); min_dynamic_m is the closest approach of the vehicle's centre to a mover's surface, "
              "min_static_m to a static obstacle's."]  # fmt: skip
    return "\n".join(lines) + "\n"


def _plan(api: httpx.Client, scenario_doc: dict[str, Any], out_dir: Path, scenario: Scenario, base: str,
          progress: Progress) -> tuple[dict[str, Any], dict[str, Any], float]:  # fmt: skip
    started = time.perf_counter()
    response = api.post("/v1/plans", json={"scenario": scenario_doc, "planner": "msf-mtpo"})
    plan_ms = (time.perf_counter() - started) * 1e3
    plan = _check(response, 201)
    (out_dir / "plan.json").write_bytes(response.content)
    stages = {k: np.asarray(plan["stages"][f"{k}_enu_m"]) for k in ("search", "pruned", "smoothed")}
    plot_plan(scenario, stages, out_dir / "plan.png", title=f"{scenario.name}: msf-mtpo via POST /v1/plans")
    m = plan["metrics"]
    progress(
        f"      plan {plan['id']}: {m['length_m']:.2f} m, {m['turning_points']} turning points, "
        f"{plan['timing_ms']['total']:.1f} ms planning, {plan_ms:.1f} ms round trip"
    )
    progress(f"      view: {base}/view/plans/{plan['id']}")
    return plan, stages, plan_ms


def run_service_demo(
    scenario_path: Path,
    out_dir: Path,
    *,
    speedup: float = 5.0,
    modes: tuple[str, ...] = MODES,
    progress: Progress = print,
) -> dict[str, Any]:
    """Plan ``scenario_path`` and fly it in each of ``modes`` through the service; returns the summary written."""
    began = time.monotonic()
    out_dir.mkdir(parents=True, exist_ok=True)
    database = out_dir / "msf-gcs.db"
    for stale in (database, database.with_suffix(".db-wal"), database.with_suffix(".db-shm")):
        stale.unlink(missing_ok=True)
    scenario_doc = json.loads(scenario_path.read_text(encoding="utf-8"))
    scenario = load_scenario(scenario_doc)
    steps = 3 + len(modes)
    port = free_udp_port()
    progress(f"[1/{steps}] simulator on {scenario.name} ({speedup:g}x real time) and the service ...")
    sim = EmbeddedSim(scenario_path, speedup=speedup, log_path=out_dir / f"sim-{modes[0]}.jsonl", port=port)
    sim.__enter__()
    records: dict[str, dict[str, Any]] = {}
    try:
        settings = Settings(db_url=f"sqlite:///{database}", vehicles=(sim.vehicle_url,), link_time_scale=1 / speedup)
        with ServiceThread(create_app(settings)) as base, httpx.Client(base_url=base, timeout=60) as api:
            progress(f"      service at {base} (API docs {base}/docs); the browser views work while the demo runs")
            sysid = _wait_vehicle(api)
            progress(f"[2/{steps}] POST /v1/plans (msf-mtpo) ...")
            plan, stages, plan_ms = _plan(api, scenario_doc, out_dir, scenario, base, progress)
            for index, mode in enumerate(modes):
                if index:  # the same vehicle, reset to the start: a new simulator on the same port
                    sim.close()
                    sim = EmbeddedSim(scenario_path, speedup=speedup, log_path=out_dir / f"sim-{mode}.jsonl", port=port)
                    sim.__enter__()
                    sysid = _wait_vehicle(api)
                progress(f"[{3 + index}/{steps}] POST /v1/flights (mode {mode}) ...")
                records[mode] = _fly(api, base, sysid, plan["id"], mode, progress)
    finally:
        sim.close()
    progress(f"[{steps}/{steps}] pictures and summary ...")
    rows = []
    for mode, record in records.items():
        (out_dir / f"flight-{mode}.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        truth = flight_truth(read_sim_log(out_dir / f"sim-{mode}.jsonl"), scenario.start_enu_m, scenario.goal_enu_m)
        plot_plan(
            scenario,
            {**stages, "flown": truth.track_enu_m},
            out_dir / f"flight-{mode}.png",
            title=f"{scenario.name}: flown in {mode} mode ({record['flight']['state']})",
            movers=truth.movers_enu_m,
        )
        rows.append(_row(mode, record, truth.to_dict(), scenario.goal_enu_m))
    m = plan["metrics"]
    summary = {
        "scenario": scenario.name,
        "plan_id": plan["id"],
        "plan_status": plan["status"],
        "plan_length_m": m["length_m"],
        "plan_turning_points": m["turning_points"],
        "plan_min_clearance_m": m["min_clearance_m"],
        "planning_ms": plan["timing_ms"]["total"],
        "post_plans_round_trip_ms": round(plan_ms, 1),
        "speedup": speedup,
        "demo_wall_s": round(time.monotonic() - began, 1),
        "flights": rows,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    (out_dir / "summary.md").write_text(_markdown(summary, rows), encoding="utf-8")
    return summary
