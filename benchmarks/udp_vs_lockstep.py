"""The same episodes in the lockstep harness and over UDP against ``msf-gcs sim --speedup 10`` (run manually).

    nice -n 10 .venv/bin/python -m benchmarks.udp_vs_lockstep --scenarios tests/fixtures/avoid-suite-100 \
        --episodes 50 --out udp.jsonl

``--episodes N`` picks N episodes, every tier in its share of the suite (the first episodes of each tier).
For each episode: the lockstep run (``msf_gcs.avoidbench.run_episode``: re-plans applied
synchronously, ``--lockstep-replan-latency`` to delay them), then the same ground loop (``FlightLoop``, same
configuration: hold until departure, end at the goal) over loopback UDP against the simulator in a subprocess at
``--speedup``, its re-plans in a worker (``--replans process``, the ``msf-gcs fly`` default) so that the
setpoint stream never waits for one. The UDP outcome is read from the simulator's own log (collision, failsafe,
limit_clamp events) and the ground's outcome. Per episode (one JSON line, also to ``--out``): both outcomes,
whether they agree, the UDP setpoint stream in vehicle time (rate, longest gap, gaps over 3 periods), the
vehicle's failsafes and clamps, the re-plans and how long each took from request to applied result (vehicle
seconds: at ``--speedup 10`` a re-plan of 50 ms of wall time is 0.5 s of flight). Then the tally against the
issue's target: same outcomes, rate within +-5 %, no gap over 3 periods, no failsafe.

``--replan-latency S`` applies every re-plan S seconds of vehicle time after its request on both sides: the
lockstep harness computes it at once and applies it then, the UDP flight's worker result waits for that
deadline (``msf-gcs fly --replan-latency``). Whenever a re-plan takes less than S of vehicle time (at
``--speedup 10``, S / 10 of wall time), both flights follow the same path from the same tick.
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench import run_episode
from msf_gcs.flight import (
    FlightConfig,
    FlightController,
    FlightEvent,
    FlightLoop,
    FlightPlan,
    make_avoider,
    setpoint_stats,
)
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
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if "udpin:127.0.0.1:" in line:
            return process, int(line.strip().rsplit(":", 1)[1])
    process.kill()
    raise RuntimeError("the simulator did not start")


async def _fly(controller: FlightController, port: int) -> tuple[FlightController, list[FlightEvent]]:
    config = controller.config
    seen: list[FlightEvent] = []
    transport = MavutilTransport(
        f"udpout:127.0.0.1:{port}", system_id=config.system_id, component_id=config.component_id
    )
    loop = FlightLoop(transport, controller)
    loop.subscribe(seen.append)
    await loop.start()
    try:
        await loop.wait(timeout_s=600.0)
    except TimeoutError:
        await loop.close()
    return controller, seen


def udp_episode(
    suite: Path,
    entry: dict[str, Any],
    manifest: dict[str, Any],
    speedup: float,
    replans: str,
    replan_latency_s: float = 0.0,
) -> dict[str, Any]:
    path = suite / entry["file"]
    scenario = load_scenario(path)
    default_radius = float(manifest.get("default_radius_m", 1.0))
    flight_plan = FlightPlan.from_document(plan_to_dict(plan(scenario), scenario, {}), default_radius_m=default_radius)
    limit = float((entry.get("certificate") or {}).get("time_limit_s") or 3.0 * entry["nominal_time_s"])
    depart = float(entry.get("depart_s", manifest.get("depart_s", 8.0)))
    config = FlightConfig(depart_s=depart, land=False, flight_timeout_s=limit,
                          hold_timeout_s=min(30.0, limit), quiet_streams=True, connect_timeout_s=60.0)  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "sim.jsonl"
        # the avoider (and its re-plan worker) before the simulator: its clock, and the movers, start at once
        avoider = make_avoider("apf", flight_plan, replans=replans, replan_latency_s=replan_latency_s)
        controller = FlightController(flight_plan, avoider, config)
        process, port = _start_sim(path, log, speedup)
        try:
            controller, seen = asyncio.run(_fly(controller, port))
        finally:
            process.terminate()
            process.wait(timeout=10)
        events = [json.loads(line) for line in log.read_text().splitlines() if '"event"' in line]
    kinds = [e["event"] for e in events]
    start, end = controller.follow_start_s, controller.follow_end_s
    if end != end:  # not at the goal: the stream up to the end of the flight
        end = controller.setpoint_times[-1] if controller.setpoint_times else start
    outcome = controller.outcome
    if "collision" in kinds:
        kind = "collision"
    elif outcome is not None and outcome.code == 0:
        kind = "success"
    elif outcome is not None and outcome.code == 7:
        kind = "hold"
    else:
        kind = "timeout" if outcome is None or "time out" in outcome.reason else "failed"
    period = 1.0 / config.rate_hz
    times = [t for t in controller.setpoint_times if start <= t <= end]
    stream = setpoint_stats(times, period)
    stats = controller.avoider.stats
    windows = _replan_windows(seen)
    gaps = [(a, b - a) for a, b in itertools.pairwise(times) if b - a > 3.0 * period + 1e-6]
    during = sum(any(lo - period <= a <= hi + period for lo, hi in windows) for a, _ in gaps)
    return {
        "outcome": kind,
        "reason": outcome.reason if outcome else None,
        "failsafes": kinds.count("failsafe"),
        "sim_modes": [[e.get("t"), e.get("mode"), e.get("reason")] for e in events if e["event"] == "mode"],
        "sim_events": sorted({k for k in kinds if k not in ("mode",)}),
        "limit_clamps": kinds.count("limit_clamp"),
        "setpoints": stream,
        "gaps": [[round(a, 2), round(g, 3)] for a, g in gaps],
        "gaps_during_replan": during,
        "replans": stats.replans,
        "replans_failed": stats.replans_failed,
        "replans_dropped": stats.replans_dropped,
        "replan_wait_s": [round(w, 3) for w in stats.replan_wait_s],
        "replan_ms": [round(m, 1) for m in stats.replan_ms],
        "follow_s": round(end - start, 2) if end == end and start == start else None,
        "follow_start_s": round(start, 2) if start == start else None,  # the departure: depart_s, or late
    }


def _replan_windows(events: list[FlightEvent]) -> list[tuple[float, float]]:
    """(request, result applied or dropped) vehicle times of every re-plan, from the controller's events."""
    windows: list[tuple[float, float]] = []
    opened: float | None = None
    for event in events:
        if event.kind != "avoider":
            continue
        if event.detail.startswith("replan_request"):
            opened = event.t_s if opened is None else opened
        elif event.detail.startswith(("replan_ok", "replan_failed", "replan_dropped")) and opened is not None:
            windows.append((opened, event.t_s))
            opened = None
    return windows


def spread(entries: list[dict[str, Any]], count: int) -> list[dict[str, Any]]:
    """``count`` entries, every tier in its share of the suite (at least one each), the first of each tier, in
    the suite's order (all of them when there are fewer)."""
    if count >= len(entries):
        return list(entries)
    tiers: dict[str, list[dict[str, Any]]] = {}
    for entry in entries:
        tiers.setdefault(entry["tier"], []).append(entry)
    share = {t: max(1, round(count * len(e) / len(entries))) for t, e in tiers.items()}
    while sum(share.values()) > count:  # rounding: take from the largest tiers
        share[max(share, key=lambda t: share[t])] -= 1
    while sum(share.values()) < count:
        share[max(share, key=lambda t: len(tiers[t]) - share[t])] += 1
    chosen = {id(entry) for t, group in tiers.items() for entry in group[: share[t]]}
    return [e for e in entries if id(e) in chosen]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--scenarios", required=True)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--speedup", type=float, default=10.0)
    parser.add_argument("--replans", choices=["process", "thread", "sync"], default="process")
    parser.add_argument("--lockstep-replan-latency", type=float, default=0.0)
    parser.add_argument(
        "--replan-latency",
        type=float,
        help="S: re-plans applied S s of vehicle time after the request on both sides (the lockstep harness's "
        "latency and the UDP flight's deadline)",
    )
    parser.add_argument("--out", help="append one JSON line per episode here")
    parser.add_argument("--skip", type=int, default=0, help="skip the first K chosen episodes (resume)")
    args = parser.parse_args()
    suite = Path(args.scenarios)
    manifest = load_manifest(suite / "manifest.json")
    chosen = spread(manifest["episodes"], args.episodes)[args.skip :]
    sink = Path(args.out).open("a", encoding="utf-8") if args.out else None  # noqa: SIM115
    rows = []
    rate = 20.0
    if args.replan_latency is not None:
        args.lockstep_replan_latency = args.replan_latency
    for entry in chosen:
        lock = run_episode(
            suite, entry, manifest, "apf", stop_on_collision=False, replan_latency_s=args.lockstep_replan_latency
        ).row
        started = time.perf_counter()
        udp = udp_episode(suite, entry, manifest, args.speedup, args.replans, args.replan_latency or 0.0)
        row = {
            "index": entry["index"],
            "tier": entry["tier"],
            "lockstep": lock["outcome"],
            "udp": udp["outcome"],
            "same": lock["outcome"] == udp["outcome"],
            "udp_reason": udp["reason"],
            "udp_failsafes": udp["failsafes"],
            "udp_sim_modes": udp["sim_modes"],
            "udp_sim_events": udp["sim_events"],
            "udp_clamps": udp["limit_clamps"],
            "udp_setpoints": udp["setpoints"],
            "udp_gaps": udp["gaps"],
            "udp_gaps_during_replan": udp["gaps_during_replan"],
            "udp_replans": udp["replans"],
            "udp_replans_failed": udp["replans_failed"],
            "udp_replans_dropped": udp["replans_dropped"],
            "udp_replan_wait_s": udp["replan_wait_s"],
            "udp_replan_ms": udp["replan_ms"],
            "lockstep_replans": lock["replans"],
            "lockstep_setpoints": lock["setpoints"],
            "udp_follow_start_s": udp["follow_start_s"],
            "udp_wall_s": round(time.perf_counter() - started, 1),
        }
        rows.append(row)
        line = json.dumps(row)
        print(line, flush=True)
        if sink is not None:
            sink.write(line + "\n")
            sink.flush()
    if sink is not None:
        sink.close()
    rates = [r["udp_setpoints"]["rate_hz"] for r in rows if r["udp_setpoints"]["rate_hz"]]
    in_band = sum(abs(x - rate) <= 0.05 * rate for x in rates)
    gaps = sum(r["udp_setpoints"]["gaps_over_3_periods"] for r in rows)
    gaps_replan = sum(r["udp_gaps_during_replan"] for r in rows)
    longest = max((r["udp_setpoints"]["longest_gap_s"] or 0.0 for r in rows), default=0.0)
    failsafes = sum(r["udp_failsafes"] for r in rows)
    waits = [w for r in rows for w in r["udp_replan_wait_s"]]
    differ = [(r["index"], r["tier"], r["lockstep"], r["udp"]) for r in rows if not r["same"]]
    print(
        f"{len(rows) - len(differ)}/{len(rows)} same outcome (differ: {differ}); UDP setpoint rate "
        f"{min(rates, default=0):.2f}-{max(rates, default=0):.2f} Hz (median "
        f"{statistics.median(rates) if rates else 0:.2f}; {in_band}/{len(rates)} within +-5 %), longest gap "
        f"{longest:.3f} s, gaps over 3 periods {gaps} ({gaps_replan} during a re-plan), "
        f"offboard-loss failsafes {failsafes}; re-plans {len(waits)}, "
        f"request to result median {statistics.median(waits) if waits else 0:.3f} s, max {max(waits, default=0):.3f} s "
        "(vehicle time)"
    )


if __name__ == "__main__":
    main()
