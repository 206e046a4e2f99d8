"""``msf-gcs sim --scenario S [--mavlink URL]... [--speedup N] [--log FLIGHT.jsonl] [--duration-s T]``.

Runs the simulated PX4 quadrotor of ``sim`` until SIGINT/SIGTERM or ``--duration-s`` of simulation time. With no
``--mavlink`` it sends like PX4 SITL to UDP 14550 (GCS) and 14540 (API).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from types import FrameType
from typing import Any

from msf_gcs.cli.common import fail
from sim import Simulator, parse_url, read_scenario
from sim.runner import DEFAULT_LINKS

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("sim", help="run the simulated PX4 quadrotor for a scenario")
    parser.add_argument("--scenario", required=True, help="msf-scenario/1 JSON file")
    parser.add_argument(
        "--mavlink",
        action="append",
        default=[],
        metavar="URL",
        help="udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT, optionally ?key=HEX64 to sign; repeatable "
        f"(default: {' and '.join(DEFAULT_LINKS)})",
    )
    parser.add_argument("--speedup", default="1", help="simulation time per wall time (default 1)")
    parser.add_argument("--log", default=None, metavar="FLIGHT.jsonl", help="write a JSON-lines flight log")
    parser.add_argument("--duration-s", default=None, help="stop after this much simulation time")
    parser.set_defaults(handler=run)


def _positive(text: str | None, name: str, high: float) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= high):
        raise ValueError(f"{name}: must be a number in (0, {high:g}], got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    try:
        scenario = read_scenario(args.scenario)
        links = [parse_url(url) for url in (args.mavlink or DEFAULT_LINKS)]
        speedup = _positive(args.speedup, "--speedup", 1000.0) or 1.0
        duration_s = _positive(args.duration_s, "--duration-s", 1e9)
    except ValueError as error:
        fail(str(error))
        return 2
    if args.log is not None:
        try:
            with open(args.log, "a", encoding="utf-8"):
                pass
        except OSError as error:
            fail(f"--log: cannot write {args.log!r}: {error.strerror or error}")
            return 2
    try:
        simulator = Simulator(scenario, links, speedup=speedup, log_path=args.log)
    except (OSError, ValueError) as error:
        fail(f"--mavlink: cannot open the links: {error}")
        return 2

    def _stop(signum: int, frame: FrameType | None) -> None:
        simulator.stop()

    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        print(f"msf-gcs sim: '{scenario.name}' vehicle 1/1 (PX4 quadrotor), speedup {speedup:g}", flush=True)
        for address in simulator.addresses:
            print(f"msf-gcs sim: MAVLink on {address}", flush=True)
        simulator.run(duration_s)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        simulator.close()
    print(f"msf-gcs sim: stopped at t={simulator.autopilot.t_s:.2f} s", file=sys.stdout, flush=True)
    return 0
