"""Bite check of a suite through the simulator: fly every episode's nominal trajectory with no avoidance and count
the simulator's collision reports (run manually).

    .venv/bin/python -m benchmarks.suite_bite --scenarios DIR [--limit 200]

The simulator's autopilot runs in-process, in lockstep: arm, take off to the start, hold it in offboard, and from
the suite's departure time stream position + velocity feed-forward setpoints (type mask 2496) of the nominal
trajectory (the global path at cruise speed) at 20 Hz, as a "no avoidance" pure pursuit would. A collision is the
simulator's own ``collision`` event with a moving obstacle. Prints per tier: episodes, collided, rate; the note
requires >= 95 % per tier. (``manifest.json`` already holds the kinematic version, ``nominal_collides``.)
"""

from __future__ import annotations

import argparse
import math
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from msf_gcs.suite import Nominal, load_manifest
from planners import PlanStatus, load_scenario, plan
from sim.autopilot import Autopilot
from sim.modes import Mode
from sim.scenario import read_scenario

POS_VEL_MASK = 2496


class _Ground:
    def __init__(self) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)

    def command(self, command: int, *params: float) -> Any:
        values = [*params, *([0.0] * (7 - len(params)))]
        msg = self.mav.command_long_encode(1, 1, command, 0, *values)
        msg.pack(self.mav)
        return msg

    def setpoint(self, pos_ned: np.ndarray, vel_ned: np.ndarray) -> Any:
        msg = self.mav.set_position_target_local_ned_encode(0, 1, 1, 1, POS_VEL_MASK, *pos_ned, *vel_ned, 0, 0, 0, 0, 0)
        msg.pack(self.mav)
        return msg


def fly_nominal(path: Path, depart_s: float) -> dict[str, Any]:
    """Fly one episode file's nominal trajectory without avoidance; the simulator's collisions with movers."""
    scenario = load_scenario(path)
    result = plan(scenario)
    if result.status is not PlanStatus.EXACT:
        return {"collided": False, "error": result.status.value}
    nominal = Nominal(
        path_enu_m=np.asarray(result.path_enu_m), speed_mps=scenario.vehicle.cruise_speed_mps, depart_s=depart_s
    )
    ap, ground = Autopilot(read_scenario(path)), _Ground()
    spawn = np.asarray(ap.scenario.spawn_enu_m)
    to_ned = lambda p: np.array([p[1] - spawn[1], p[0] - spawn[0], -(p[2] - spawn[2])])  # noqa: E731
    ap.params.set("MIS_TAKEOFF_ALT", float(scenario.start_enu_m[2] - spawn[2]))
    ap.on_message(ground.command(400, 1), ap.t_s)
    ap.on_message(ground.command(22, *([math.nan] * 7)), ap.t_s)
    end = depart_s + nominal.duration_s + 2.0
    while ap.t_s < end:
        t = ap.t_s
        if ap.mode in (Mode.HOLD, Mode.OFFBOARD) and not ap.state.landed:
            s = min(max(nominal.speed_mps * (t - depart_s), 0.0), nominal.length_m)
            moving = depart_s <= t and s < nominal.length_m
            vel = nominal.tangent(s) * nominal.speed_mps if moving else np.zeros(3)
            ap.on_message(ground.setpoint(to_ned(nominal.at_arc(s)[0]), np.array([vel[1], vel[0], -vel[2]])), t)
            if ap.mode == Mode.HOLD:
                ap.on_message(ground.command(176, 1, 6, 0), t)
        ap.on_tick(t + 0.05)
    hits = [e for e in ap.events if e["event"] == "collision" and not str(e["obstacle"]).startswith("obstacles")]
    late = ap.mode != Mode.OFFBOARD
    return {"collided": bool(hits), "first_s": hits[0]["t"] if hits else None, "offboard_lost": late}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenarios", required=True, help="a suite folder (msf-gcs scenarios generate)")
    parser.add_argument("--limit", type=int, default=200, help="first N episodes (default 200)")
    args = parser.parse_args()
    folder = Path(args.scenarios)
    manifest = load_manifest(folder / "manifest.json")
    rows: dict[str, list[bool]] = defaultdict(list)
    start = time.monotonic()
    for entry in manifest["episodes"][: args.limit]:
        outcome = fly_nominal(folder / entry["file"], float(entry["depart_s"]))
        rows[entry["tier"]].append(outcome["collided"])
        if outcome.get("offboard_lost") or outcome.get("error"):
            print(f"  {entry['file']}: {outcome}")
    flown = sum(map(len, rows.values()))
    print(f"no-avoidance flights through the simulator, {flown} episodes in {time.monotonic() - start:.0f} s")
    for tier in sorted(rows):
        hits = rows[tier]
        print(f"  {tier}: {sum(hits):>4} / {len(hits):<4} collided ({100.0 * sum(hits) / len(hits):5.1f} %)")


if __name__ == "__main__":
    main()
