"""``msf-gcs fly PLAN.json --vehicle URL``: fly a plan in OFFBOARD with the avoider, from take-off to landing.

Connects, arms, takes off to the first point of ``path_enu_m``, switches to OFFBOARD and streams position +
velocity feed-forward + yaw setpoints (type mask 2496) at ``--rate-hz`` on the vehicle's clock, follows the path
with the avoider (moving obstacles from ADSB_VEHICLE only; its re-plans in a worker process, ``--replans``, so
the stream keeps its rate while one runs), lands at the goal. Ctrl-C stops streaming and
commands Hold. Exit codes: 0 landed within 1 m of the goal without a collision report; 1 other failures
(collision, off the goal, link lost, time out); 2 invalid input; 3 plan not ``exact``; 4 no vehicle; 5 the
vehicle refused arming, take-off or OFFBOARD; 6 offboard lost (the vehicle's failsafe); 7 a HOLD that did not
recover; 130 stopped by Ctrl-C.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import signal
from pathlib import Path
from typing import IO, Any

from msf_gcs.cli.common import fail
from msf_gcs.flight import (
    FlightConfig,
    FlightController,
    FlightEvent,
    FlightLoop,
    FlightPlan,
    available_avoiders,
    flight_summary,
    make_avoider,
)
from vehicle_link import MavutilTransport

__all__ = ["register"]

_INVALID, _NOT_EXACT = 2, 3


def register(sub: Any) -> None:
    parser = sub.add_parser("fly", help="fly a plan in OFFBOARD with the avoider (take-off to landing)")
    parser.add_argument("plan", help="msf-plan/1 file (msf-gcs plan --out)")
    parser.add_argument("--vehicle", required=True, metavar="URL", help="e.g. udpin:0.0.0.0:14540")
    parser.add_argument("--rate-hz", type=float, default=20.0, help="setpoint rate, 20-50 Hz (20)")
    parser.add_argument("--log", metavar="FLIGHT.jsonl", help="ground log: one record per control tick, events")
    parser.add_argument("--out", metavar="SUMMARY.json", help="write the flight summary")
    parser.add_argument("--avoider", default="apf", help=f"one of {', '.join(available_avoiders())} (apf)")
    parser.add_argument("--timeout-s", type=float, default=10.0, help="how long to wait for the vehicle (10 s)")
    parser.add_argument("--hold-timeout-s", type=float, default=30.0, help="give up a HOLD after this long (30 s)")
    parser.add_argument("--default-radius-m", type=float, default=1.0, help="radius of unknown ADS-B tracks (1.0)")
    parser.add_argument(
        "--replans",
        choices=["process", "thread", "sync"],
        default="process",
        help="where re-plans run: a worker process (default) or thread, the setpoints streaming meanwhile; or "
        "sync, inside the control tick (the stream pauses for each)",
    )
    parser.add_argument(
        "--replan-latency",
        type=float,
        default=0.0,
        metavar="S",
        help="apply no re-plan sooner than S s of vehicle time after its request (a deadline: the flight then "
        "does not depend on how fast a re-plan was, as with avoid-bench --replan-latency S) (0: on arrival)",
    )
    parser.set_defaults(handler=run)


def _log_line(stream: IO[str] | None, record: dict[str, Any]) -> None:
    if stream is not None:
        stream.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")


def _printer(log_file: IO[str] | None) -> Any:
    def show(event: FlightEvent) -> None:
        _log_line(log_file, {"t": round(event.t_s, 3), "event": event.kind, "detail": event.detail})
        if event.kind == "avoider" and event.detail.startswith("mode"):
            return
        print(f"[{event.t_s:7.2f} s] {event.kind}: {event.detail}", flush=True)

    return show


async def _fly(loop: FlightLoop) -> int:
    stopping = asyncio.Event()
    aio = asyncio.get_running_loop()
    with contextlib.suppress(NotImplementedError, RuntimeError):  # not on every platform
        aio.add_signal_handler(signal.SIGINT, stopping.set)
    await loop.start()
    waiter = asyncio.create_task(loop.wait())
    stopper = asyncio.create_task(stopping.wait())
    last_status = 0.0
    while not waiter.done():
        done, _ = await asyncio.wait({waiter, stopper}, timeout=2.0, return_when=asyncio.FIRST_COMPLETED)
        if stopper in done:
            print("stopping: no more setpoints, commanding Hold ...", flush=True)
            await loop.stop()
            break
        status = loop.status()
        if status["phase"] == "follow" and status["t_s"] is not None and status["t_s"] - last_status >= 2.0:
            last_status = status["t_s"]
            print(
                f"  t {status['t_s']:7.1f} s  {status['mode']:<7} goal {status['goal_distance_m']} m  "
                f"tracks {status['tracks']}  re-plans {status['replans']}",
                flush=True,
            )
    stopper.cancel()
    with_outcome = loop.outcome
    await loop.close()
    aio.remove_signal_handler(signal.SIGINT)
    return with_outcome.code if with_outcome is not None else 1


def run(args: argparse.Namespace) -> int:
    try:
        plan = FlightPlan.from_file(args.plan, default_radius_m=args.default_radius_m)
        config = FlightConfig(
            rate_hz=args.rate_hz, connect_timeout_s=args.timeout_s, hold_timeout_s=args.hold_timeout_s
        )
        # checked now; its re-plan worker once the rest is valid
        avoider = make_avoider(args.avoider, plan, replan_latency_s=args.replan_latency)
    except ValueError as error:
        fail(str(error))
        return _INVALID
    if plan.unflyable_reason is not None:
        fail(f"{args.plan}: {plan.unflyable_reason}")
        return _NOT_EXACT
    try:
        transport = MavutilTransport(args.vehicle, system_id=config.system_id, component_id=config.component_id)
    except (ValueError, OSError) as error:
        fail(f"--vehicle: {error}")
        return _INVALID
    if args.replans != "sync":
        # the worker starts (seconds)
        avoider = make_avoider(args.avoider, plan, replans=args.replans, replan_latency_s=args.replan_latency)
    log_file = Path(args.log).open("w", encoding="utf-8") if args.log else None  # noqa: SIM115
    try:
        controller = FlightController(plan, avoider, config)
        if log_file is not None:
            controller.recorder = lambda record: _log_line(log_file, record)
        loop = FlightLoop(transport, controller)
        loop.subscribe(_printer(log_file))
        print(f"flying {args.plan} ({plan.length_m:.1f} m) with avoider {avoider.name} via {args.vehicle}", flush=True)
        code = asyncio.run(_fly(loop))
    finally:
        if log_file is not None:
            log_file.close()
    outcome = controller.outcome
    if args.out:
        Path(args.out).write_text(json.dumps(flight_summary(controller), indent=1) + "\n", encoding="utf-8")
    if outcome is None or not outcome.ok:
        fail(outcome.reason if outcome is not None else "the flight did not finish")
    else:
        print(f"done: {outcome.reason}", flush=True)
    return code if outcome is not None else 1
