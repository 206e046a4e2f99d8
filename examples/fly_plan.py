"""Fly a plan file in the simulator and draw the flown track: plan -> mission -> upload -> fly -> land -> plot.

    .venv/bin/msf-gcs plan scenarios/paper-map1.json --out plan.json
    .venv/bin/python examples/fly_plan.py plan.json --log flight.jsonl --out track.png

The simulator runs in this process (a thread, ``--speedup`` times real time) on a loopback UDP port; the ground
side is ``vehicle_link.VehicleLink``, as it would be against a real autopilot.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import sys
import tempfile
import threading
from pathlib import Path

from msf_gcs.cli import main as msf_gcs
from sim import Simulator, parse_url, read_scenario
from vehicle_link import MissionOptions, VehicleLink, load_plan, plan_to_mission
from vehicle_link.transfer import TransferTimings
from vehicle_link.transport import MavutilTransport


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _fly(plan_path: str, port: int, speedup: float) -> int:
    items = plan_to_mission(load_plan(plan_path), MissionOptions(land_at_end=True))
    # the simulator's 250 ms re-request is in simulation time: scale our side's timers the same way
    timings = TransferTimings(retry_s=0.25 / speedup, request_retry_s=0.25 / speedup, inactivity_timeout_s=5.0)
    async with VehicleLink(MavutilTransport(f"udpin:127.0.0.1:{port}")) as link:
        await link.wait_vehicle(timeout_s=20)
        await link.upload_mission(items, timings=timings)
        await link.arm()
        await link.set_px4_mode("mission")
        print(f"flying {len(items)} items ...", flush=True)
        while not (link.telemetry.last_reached_seq == len(items) - 1 and not link.telemetry.armed):
            await asyncio.sleep(0.05)
        return len(items)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plan", help="msf-plan/1 file")
    parser.add_argument("--log", default="flight.jsonl", help="simulator log to write")
    parser.add_argument("--out", default="track.png", help="picture of the plan and the flown track")
    parser.add_argument("--speedup", type=float, default=10.0)
    args = parser.parse_args()
    scenario = json.loads(Path(args.plan).read_text(encoding="utf-8"))["scenario"]
    port = _free_port()
    with tempfile.TemporaryDirectory() as folder:
        scenario_file = Path(folder) / "scenario.json"
        scenario_file.write_text(json.dumps(scenario), encoding="utf-8")
        sim = Simulator(
            read_scenario(scenario_file), [parse_url(f"udpout:127.0.0.1:{port}")], speedup=args.speedup,
            log_path=Path(args.log),
        )  # fmt: skip
    thread = threading.Thread(target=sim.run, daemon=True)
    thread.start()
    try:
        count = asyncio.run(_fly(args.plan, port, args.speedup))
    finally:
        sim.stop()
        thread.join(10)
        sim.close()
    print(f"all {count} items reached, landed and disarmed; log in {args.log}")
    return msf_gcs(["plot", args.plan, "--flight", args.log, "--out", args.out])


if __name__ == "__main__":
    sys.exit(main())
