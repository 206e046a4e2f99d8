"""``msf-gcs validate SCENARIO``: check a scenario file and summarise it, with the size of its planning lattice.

Exit 0 when valid, 2 (one line naming the field) when not, or when its lattice exceeds the planner's default
limits (``planners.admission.LatticeLimits``; ``msf-gcs plan --max-lattice-nodes`` raises them)."""

from __future__ import annotations

import argparse
from typing import Any

from msf_gcs.cli.common import fail, read_scenario
from planners.admission import LatticeLimits, admit

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("validate", help="check a msf-scenario/1 file and summarise it")
    parser.add_argument("scenario", help="scenario JSON file")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenario = read_scenario(args.scenario)
    if scenario is None:
        return 2
    try:
        lattice = admit(scenario, LatticeLimits())
    except ValueError as error:
        fail(str(error))
        return 2
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    size = " x ".join(f"{h - lo:g}" for lo, h in zip(low, high, strict=True))
    print(
        f"{args.scenario}: valid msf-scenario/1 '{scenario.name}': bounds {size} m, "
        f"resolution {scenario.resolution_m:g} m, {lattice.describe()}, {len(scenario.obstacles)} obstacles, "
        f"{len(scenario.dynamic_obstacles)} moving, r_safe {scenario.vehicle.r_safe_m:g} m"
    )
    return 0
