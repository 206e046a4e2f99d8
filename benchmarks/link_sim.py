"""Mission transfers against the project's simulator (``sim``) through the lossy relay (run manually).

    .venv/bin/python -m benchmarks.link_sim                 # 500 items, 30 % loss each way, speedup 1 and 5
    .venv/bin/python -m benchmarks.link_sim --speedup 1 --runs 3

The simulator runs in-process (a thread) and re-requests after 250 ms of simulation time, so ``--speedup 1`` is
production timing and ``--speedup 5`` a vehicle re-requesting after 50 ms (its 5 s abort shrinks alike). The
ground link uses production timings at speedup 1 and the same scale otherwise. After the upload, MAVSDK reads
the mission over a second, clean link: it must hold exactly the items uploaded, in order.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

from sim import Simulator, parse_url, read_scenario
from tests.vehicle_link.plans import make_plan_dict
from tests.vehicle_link.relay import LossyRelay, free_udp_port
from vehicle_link import TransferTimings, VehicleLink, plan_from_dict, plan_to_mission
from vehicle_link.transport import MavutilTransport


async def _mavsdk_items(port: int) -> list[Any]:
    ground = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await ground.add_any_connection(f"udpin://127.0.0.1:{port}")
        drone = await ground.first_autopilot(timeout_s=20.0)
        if drone is None:
            raise RuntimeError("MAVSDK found no autopilot")
        return list(await MissionRawAsync(drone).download_mission())
    finally:
        ground.destroy()


async def _run(n_items: int, loss: float, speedup: float, seed: int) -> str:
    data = make_plan_dict(n_items - 1)  # takeoff + speed item + (n - 2) waypoints ~ n items
    items = plan_to_mission(plan_from_dict(data))
    scale = 1.0 / speedup
    timings = TransferTimings(retry_s=0.5 * scale, request_retry_s=0.25 * scale, inactivity_timeout_s=5.0)
    ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
    mavsdk_port = free_udp_port()  # MAVSDK binds it itself
    with tempfile.TemporaryDirectory() as tmp:
        scenario_file = Path(tmp) / "scenario.json"
        scenario_file.write_text(json.dumps(data["scenario"]))
        async with LossyRelay(
            ("127.0.0.1", ground.local_port), loss=loss, duplicate=0.05, reorder=0.1, seed=seed
        ) as relay:
            urls = [f"udpout:127.0.0.1:{relay.vehicle_port}", f"udpout:127.0.0.1:{mavsdk_port}"]
            sim = Simulator(read_scenario(scenario_file), [parse_url(u) for u in urls], speedup=speedup)
            thread = threading.Thread(target=sim.run, daemon=True)
            thread.start()
            try:
                async with VehicleLink(ground) as link:
                    await link.wait_vehicle(timeout_s=20)
                    started = time.monotonic()
                    stats = await link.upload_mission(items, timings=timings)
                    upload_s = time.monotonic() - started
                theirs = await _mavsdk_items(mavsdk_port)
            finally:
                sim.stop()
                thread.join(10)
                sim.close()
    same = len(theirs) == len(items) and all(
        (a.seq, a.command, a.x_dege7, a.y_dege7) == (b.seq, b.command, b.x, b.y) and abs(a.z_m - b.z) < 1e-4
        for a, b in zip(items, theirs, strict=True)
    )
    return (
        f"{len(items)} items, {loss:.0%} loss each way, sim speedup {speedup:g}: upload {upload_s:.1f} s "
        f"(ground re-sends {stats.resends}, repeated requests {stats.duplicates_received}); "
        f"MAVSDK read-back over a clean link identical: {same}; relay dropped {relay.stats.dropped}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--items", type=int, default=500)
    parser.add_argument("--loss", type=float, default=0.3)
    parser.add_argument("--speedup", type=float, action="append", default=None)
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    for speedup in args.speedup or [1.0, 5.0]:
        for run in range(args.runs):
            try:
                line = asyncio.run(_run(args.items, args.loss, speedup, args.seed + run))
            except Exception as error:  # a benchmark reports failures
                line = f"FAILED: {type(error).__name__}: {error}"
            print(f"sim run {run + 1}: {line}", flush=True)


if __name__ == "__main__":
    main()
