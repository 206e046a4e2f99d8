"""Mission-transfer benchmark (run manually, not by pytest).

    .venv/bin/python -m benchmarks.link_mission                      # all three cases below
    .venv/bin/python -m benchmarks.link_mission --case lossy --runs 3
    .venv/bin/python -m benchmarks.link_mission --case lossy-fast
    .venv/bin/python -m benchmarks.link_mission --case clean

Cases (loopback UDP, ephemeral ports; the vehicle is the PX4-like test vehicle ``tests/vehicle_link/fake_vehicle.py``):

* ``lossy``: 500 items through a relay dropping 30 % of datagrams each way (ACKs included, plus 5 % duplicates and
  10 % reordered), production timings: ground re-send 0.5 s, inactivity deadline 5 s, vehicle re-request 0.25 s;
* ``lossy-fast``: the same with the vehicle re-requesting after 0.05 s;
* ``clean``: 10 000 items on a clean link;
* ``rates``: 20 items, 10 uploads each at 10 %, 30 % and 50 % loss each way, production timings (the figure
  ``../shared/VEHICLE.md`` gives for MAVSDK 4.1: 8/10 at 10 %, 3/10 at 30 %);
* ``virtual``: the ``lossy`` case in virtual time (``tests/vehicle_link/virtual_net.py``, no sockets), one line per
  seed with the virtual duration: what the transfer costs at production timings without waiting for it.

Each run uploads, then downloads through the same link and checks the stored mission is identical, every item
received once and in order.
"""

from __future__ import annotations

import argparse
import asyncio
import time
from dataclasses import dataclass

from tests.vehicle_link.fake_vehicle import FakeVehicle
from tests.vehicle_link.relay import LossyRelay
from tests.vehicle_link.scripted import PEER
from tests.vehicle_link.scripted import items as make_items
from tests.vehicle_link.vehicle_model import VehicleModel
from tests.vehicle_link.virtual_net import VirtualNet
from vehicle_link import MissionUpload, TransferTimings, VehicleLink
from vehicle_link.transport import MavutilTransport

PRODUCTION = TransferTimings(retry_s=0.5, inactivity_timeout_s=5.0)


@dataclass(frozen=True, kw_only=True)
class Case:
    items: int
    loss: float
    vehicle_rerequest_s: float


CASES = {
    "lossy": Case(items=500, loss=0.3, vehicle_rerequest_s=0.25),
    "lossy-fast": Case(items=500, loss=0.3, vehicle_rerequest_s=0.05),
    "clean": Case(items=10_000, loss=0.0, vehicle_rerequest_s=0.25),
}


async def _run(case: Case, seed: int) -> str:
    mission = make_items(case.items)
    ground = MavutilTransport("udpin:127.0.0.1:0")  # the OS picks the port
    noise = {"duplicate": 0.05, "reorder": 0.1} if case.loss else {"duplicate": 0.0, "reorder": 0.0}
    async with LossyRelay(("127.0.0.1", ground.local_port), loss=case.loss, seed=seed, **noise) as relay:
        vehicle_end = MavutilTransport(f"udpout:127.0.0.1:{relay.vehicle_port}", system_id=1, component_id=1)
        vehicle = FakeVehicle(vehicle_end, rerequest_s=case.vehicle_rerequest_s)
        async with vehicle, VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=10)
            started = time.monotonic()
            stats = await link.upload_mission(mission, timings=PRODUCTION)
            upload_s = time.monotonic() - started
            started = time.monotonic()
            back = await link.download_mission(timings=PRODUCTION)
            download_s = time.monotonic() - started
        stored_ok = [m.seq for m in vehicle.stored] == list(range(case.items))
        once = vehicle.items_received == case.items
        back_ok = len(back) == case.items and all(a.same_content(b) for a, b in zip(mission, back, strict=True))
        return (
            f"items {case.items} loss {case.loss:.0%} vehicle re-request {case.vehicle_rerequest_s:g} s: "
            f"upload {upload_s:.1f} s (ground re-sends {stats.resends}, "
            f"repeated requests {stats.duplicates_received}), "
            f"download {download_s:.1f} s; stored in order {stored_ok}, each item accepted once {once}, "
            f"read-back identical {back_ok}; relay dropped {relay.stats.dropped} of "
            f"{relay.stats.dropped + relay.stats.forwarded - relay.stats.duplicated}"
        )


def _virtual(seed: int) -> str:
    vehicle = VehicleModel(rerequest_s=0.25)
    upload = MissionUpload(make_items(500), peer=PEER, timings=PRODUCTION)
    net = VirtualNet(loss=0.3, duplicate=0.05, reorder=0.1, seed=seed)
    end_s = net.run(upload, vehicle)
    ok = upload.outcome is not None and upload.outcome.ok and vehicle.items_received == 500
    return f"items 500 loss 30% (virtual time): upload {end_s:.1f} s, ok {ok}, dropped {net.dropped}"


def _rates(runs: int, seed: int) -> None:
    for loss in (0.1, 0.3, 0.5):
        case = Case(items=20, loss=loss, vehicle_rerequest_s=0.25)
        results = []
        for run in range(runs):
            try:
                results.append("False" not in asyncio.run(_run(case, seed + run)))  # stored, once, read back
            except Exception:  # a failed upload is a data point here
                results.append(False)
        print(f"rates: 20 items at {loss:.0%} loss each way: {sum(results)}/{runs} uploads verified", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--case", choices=[*CASES, "virtual", "rates", "all"], default="all")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    names = [*CASES, "virtual", "rates"] if args.case == "all" else [args.case]
    for name in names:
        if name == "rates":
            _rates(max(args.runs, 10), args.seed)
            continue
        if name == "virtual":
            for run in range(max(args.runs, 10)):
                print(f"virtual run {run + 1}: {_virtual(args.seed + run)}", flush=True)
            continue
        for run in range(args.runs):
            try:
                line = asyncio.run(_run(CASES[name], args.seed + run))
            except Exception as error:  # report and go on: a benchmark shows failures, it does not hide them
                line = f"FAILED: {type(error).__name__}: {error}"
            print(f"{name} run {run + 1}: {line}", flush=True)


if __name__ == "__main__":
    main()
