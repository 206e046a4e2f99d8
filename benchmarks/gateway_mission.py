"""Sparse missions through the gateway into the simulator (run manually): timing on a clean link, seeds through loss.

    .venv/bin/python -m benchmarks.gateway_mission                      # clean x 5, then 20 lossy seeds
    .venv/bin/python -m benchmarks.gateway_mission --clean 10 --lossy 0 --speedup 1

A QGroundControl-timed client (``tests/msf_gcs/gateway/qgc.py``) uploads a sparse mission on paper-map4 through the
gateway's ``tcpin`` endpoint: six waypoints between a take-off and a landing, every straight leg through an
obstacle. *Clean*: the simulator at ``--speedup`` (1 = production timing), loopback; the figure is GCS
MISSION_COUNT to the GCS's final MISSION_ACK (which is the vehicle's own ACK, held meanwhile): target <= 1 s.
*Lossy*: the vehicle link through the lossy relay (30 % loss each way, 5 % duplicates, 10 % reordered), one seed
per run: accepted runs and whether the simulator's mission (read over its own clean link) equals the planned one.
One JSON line per run, then a summary line.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import tempfile
from pathlib import Path
from typing import Any

from tests.msf_gcs.gateway.helpers import clearance_report, map4, running, sparse_mission, stored_mission
from tests.msf_gcs.gateway.qgc import QgcClient

ROUTE6 = [(15.5, 3.5, 6.5), (25.5, 6.5, 8.5), (44.5, 15.5, 7.5), (48.5, 27.5, 13.5), (39.5, 42.5, 12.5),
          (26.5, 46.5, 10.5)]  # fmt: skip


async def one_run(speedup: float, seed: int | None) -> dict[str, Any]:
    sparse = sparse_mission(map4(), route=ROUTE6)
    with tempfile.TemporaryDirectory() as tmp:
        async with running(Path(tmp), speedup=speedup, lossy_seed=seed) as setup:
            client = QgcClient(f"tcp:127.0.0.1:{setup.port(0)}")
            try:
                await asyncio.to_thread(client.wait_heartbeat)
                result = await asyncio.to_thread(client.upload, sparse)
            finally:
                client.close()
            record = setup.missions[-1] if setup.missions else None
            stored = await stored_mission(setup.direct_port)
    dense = list(record.dense_items) if record is not None else []
    identical = len(stored) == len(dense) and all(a.same_content(b) for a, b in zip(stored, dense, strict=True))
    seconds = round(result.ack_seconds, 3) if result.ack_seconds is not None else None
    return {
        "seed": seed, "speedup": speedup, "ack": result.ack_type, "seconds": seconds,
        "failure": result.failure, "sparse": len(sparse), "dense": len(dense), "identical": identical,
        "clearance_m": round(clearance_report(stored, map4()), 4) if stored else None, "text": result.statustext[:1],
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clean", type=int, default=5, help="clean-link runs")
    parser.add_argument("--lossy", type=int, default=20, help="lossy seeds (1..N)")
    parser.add_argument("--speedup", type=float, default=1.0, help="simulator speedup for the clean runs")
    parser.add_argument("--lossy-speedup", type=float, default=5.0)
    args = parser.parse_args()
    clean = []
    for _ in range(args.clean):
        run = asyncio.run(one_run(args.speedup, None))
        clean.append(run)
        print(json.dumps(run), flush=True)
    lossy = []
    for seed in range(1, args.lossy + 1):
        run = asyncio.run(one_run(args.lossy_speedup, seed))
        lossy.append(run)
        print(json.dumps(run), flush=True)
    times = [r["seconds"] for r in clean if r["ack"] == 0]
    summary = {
        "clean_runs": len(clean), "clean_accepted": len(times),
        "clean_median_s": round(statistics.median(times), 3) if times else None,
        "clean_max_s": max(times) if times else None,
        "lossy_runs": len(lossy), "lossy_accepted": sum(r["ack"] == 0 for r in lossy),
        "lossy_identical": sum(r["identical"] for r in lossy),
        "lossy_median_s": round(statistics.median(r["seconds"] or 0.0 for r in lossy), 3) if lossy else None,
    }  # fmt: skip
    print(json.dumps({"summary": summary}), flush=True)


if __name__ == "__main__":
    main()
