"""``msf-gcs validate SCENARIO``: check a scenario file and summarise it."""

from __future__ import annotations

import argparse
from typing import Any

from msf_gcs.cli.common import read_scenario

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("validate", help="check a msf-scenario/1 file and summarise it")
    parser.add_argument("scenario", help="scenario JSON file")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenario = read_scenario(args.scenario)
    if scenario is None:
        return 2
    low, high = scenario.bounds.min_enu_m, scenario.bounds.max_enu_m
    size = " x ".join(f"{h - lo:g}" for lo, h in zip(low, high, strict=True))
    print(
        f"{args.scenario}: valid msf-scenario/1 '{scenario.name}': bounds {size} m, "
        f"resolution {scenario.resolution_m:g} m, {len(scenario.obstacles)} obstacles, "
        f"{len(scenario.dynamic_obstacles)} moving, r_safe {scenario.vehicle.r_safe_m:g} m"
    )
    return 0
