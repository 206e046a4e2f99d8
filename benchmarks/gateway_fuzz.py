"""Hostile frame streams into the gateway for a long time (run manually; the tests run a bounded number).

    .venv/bin/python -m benchmarks.gateway_fuzz                  # 10 minutes
    .venv/bin/python -m benchmarks.gateway_fuzz --minutes 1

The streams of ``tests/msf_gcs/gateway/fuzz.py`` (hypothesis: mission traffic from three GCS peers that stops
half-way or overlaps, spoofed vehicle ids, unknown message ids, wrong CRCs, truncations, bit flips, floods, random
bytes) go into a socket-less gateway, a fresh one per stream, round after round with new random seeds. A crash is
an exception out of the gateway, an exception in one of its tasks, an ERROR log record, or an output datagram that
is not one whole checked frame. Prints progress every 30 s and a final JSON line: streams, chunks and frames tried,
crashes (the target is 0) and the first few crash messages.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed

from planners import load_scenario
from tests.conftest import SCENARIOS
from tests.msf_gcs.gateway.fuzz import Harness, hostile_streams


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    scenario = load_scenario(SCENARIOS / "paper-map1.json")
    executor = ThreadPoolExecutor(2)
    totals: dict[str, Any] = {"streams": 0, "chunks": 0, "frames": 0, "bad_frames": 0, "crashes": 0, "examples": []}
    deadline = time.monotonic() + args.minutes * 60
    next_report = time.monotonic() + 30

    def one(stream: list[tuple[int, bytes]]) -> None:
        nonlocal next_report
        if time.monotonic() > deadline:
            return

        async def run() -> Harness:
            async with Harness(scenario, executor) as harness:
                await harness.feed(stream)
            return harness

        harness = asyncio.run(run())
        problems = harness.crashes + harness.check_output()
        router = harness.gateway.router
        totals["streams"] += 1
        totals["chunks"] += len(stream)
        totals["frames"] += sum(router.counters(c).rx for c in router.channels)
        totals["bad_frames"] += sum(router.counters(c).bad for c in router.channels)
        totals["crashes"] += len(problems)
        totals["examples"] = (totals["examples"] + problems)[:5]
        if time.monotonic() > next_report:
            next_report = time.monotonic() + 30
            left = max(deadline - time.monotonic(), 0.0)
            print(f"{totals['streams']} streams, {totals['frames']} frames, {totals['crashes']} crashes, "
                  f"{left / 60:.1f} min left", flush=True)  # fmt: skip

    started = time.monotonic()
    while time.monotonic() < deadline:
        round_seed = random.randrange(2**32)
        test = settings(max_examples=200, deadline=None, database=None, suppress_health_check=list(HealthCheck))(
            given(stream=hostile_streams())(one)
        )
        hypothesis_seed(round_seed)(test)()
    totals["minutes"] = round((time.monotonic() - started) / 60, 2)
    print(json.dumps(totals), flush=True)


if __name__ == "__main__":
    main()
