"""The same episodes in the lockstep harness and over UDP against ``msf-gcs sim --speedup 10`` (run manually).

    nice -n 10 .venv/bin/python -m benchmarks.udp_vs_lockstep --scenarios suite --episodes 50

For each episode: the lockstep run (``msf_gcs.avoidbench.run_episode``), then the same ground loop
(``FlightLoop``, same configuration: hold until departure, end at the goal) over loopback UDP against the
simulator in a subprocess at ``--speedup``; the UDP outcome is read from the simulator's own log (collision,
failsafe, limit_clamp events) and the ground's outcome. Prints per episode both outcomes and the setpoint-stream
statistics in vehicle time (rate, longest gap, gaps over 3 periods), and a tally of agreements.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench import run_episode
from msf_gcs.flight import FlightConfig, FlightController, FlightLoop, FlightPlan, make_avoider, setpoint_stats
from msf_gcs.plan_file import plan_to_dict
from msf_gcs.suite import load_manifest
from planners import load_scenario, plan
from vehicle_link import MavutilTransport


def _start_sim(scenario_file: Path, log: Path, speedup: float) -> tuple[subprocess.Popen[str], int]:
    process = subprocess.Popen(
        [sys.executable, "-m", "msf_gcs", "sim", "--scenario", str(scenario_file), "--mavlink",
         "udpin:127.0.0.1:0", "--speedup", str(speedup), "--log", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    assert process.stdout is not None
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if "udpin:127.0.0.1:" in line:
            return process, int(line.strip().rsplit(":", 1)[1])
    process.kill()
    raise RuntimeError("the simulator did not start")


async def _fly(flight_plan: FlightPlan, config: FlightConfig, port: int) -> FlightController:
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), config)
    ids = {"system_id": config.system_id, "component_id": config.component_id}
    loop = FlightLoop(MavutilTransport(f"udpout:127.0.0.1:{port}", **ids), controller)
    await loop.start()
    try:
        await loop.wait(timeout_s=300.0)
    except TimeoutError:
        await loop.close()
    return controller


def udp_episode(suite: Path, entry: dict[str, Any], manifest: dict[str, Any], speedup: float) -> dict[str, Any]:
    path = suite / entry["file"]
    scenario = load_scenario(path)
    flight_plan = FlightPlan.from_document(plan_to_dict(plan(scenario), scenario, {}))
    limit = float((entry.get("certificate") or {}).get("time_limit_s") or 3.0 * entry["nominal_time_s"])
    config = FlightConfig(depart_s=float(manifest["depart_s"]), land=False, flight_timeout_s=limit,
                          hold_timeout_s=min(30.0, limit), quiet_streams=True, connect_timeout_s=30.0)  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "sim.jsonl"
        process, port = _start_sim(path, log, speedup)
        try:
            controller = asyncio.run(_fly(flight_plan, config, port))
        finally:
            process.terminate()
            process.wait(timeout=10)
        events = [json.loads(line) for line in log.read_text().splitlines() if '"event"' in line]
    kinds = [e["event"] for e in events]
    start, end = controller.follow_start_s, controller.follow_end_s
    outcome = controller.outcome
    if "collision" in kinds:
        kind = "collision"
    elif outcome is not None and outcome.code == 0:
        kind = "success"
    elif outcome is not None and outcome.code == 7:
        kind = "hold"
    else:
        kind = "timeout" if outcome is None or "time out" in outcome.reason else "failed"
    stream = setpoint_stats([t for t in controller.setpoint_times if start <= t <= end], 1.0 / config.rate_hz)
    return {"outcome": kind, "reason": outcome.reason if outcome else None, "failsafes": kinds.count("failsafe"),
            "limit_clamps": kinds.count("limit_clamp"), "setpoints": stream}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", required=True)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--speedup", type=float, default=10.0)
    args = parser.parse_args()
    suite = Path(args.scenarios)
    manifest = load_manifest(suite / "manifest.json")
    same = 0
    rows = []
    for entry in manifest["episodes"][: args.episodes]:
        lock = run_episode(suite, entry, manifest, "apf", stop_on_collision=False).row
        udp = udp_episode(suite, entry, manifest, args.speedup)
        same += lock["outcome"] == udp["outcome"]
        row = {"index": entry["index"], "tier": entry["tier"], "lockstep": lock["outcome"], "udp": udp["outcome"],
               "udp_failsafes": udp["failsafes"], "udp_clamps": udp["limit_clamps"], "udp_setpoints": udp["setpoints"],
               "lockstep_setpoints": lock["setpoints"]}  # fmt: skip
        rows.append(row)
        print(json.dumps(row), flush=True)
    rates = [r["udp_setpoints"]["rate_hz"] for r in rows if r["udp_setpoints"]["rate_hz"]]
    gaps = sum(r["udp_setpoints"]["gaps_over_3_periods"] for r in rows)
    failsafes = sum(r["udp_failsafes"] for r in rows)
    print(
        f"{same}/{len(rows)} same outcome; UDP setpoint rate {min(rates, default=0):.2f}-{max(rates, default=0):.2f} "
        f"Hz, gaps over 3 periods {gaps}, offboard-loss failsafes {failsafes}"
    )


if __name__ == "__main__":
    main()
