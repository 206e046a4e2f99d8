"""``msf-gcs export PLAN.json --format qgc-plan|wpl --out FILE``: a plan's mission as a QGroundControl file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail
from msf_gcs.cli.mission_cmd import add_mission_options, read_mission
from vehicle_link import to_qgc_plan_text, to_wpl_text

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("export", help="export a plan's mission as a QGroundControl .plan or QGC WPL 110 file")
    parser.add_argument("plan", help="msf-plan/1 JSON file")
    parser.add_argument("--format", required=True, choices=("qgc-plan", "wpl"), help="qgc-plan (.plan) or wpl")
    parser.add_argument("--out", required=True, metavar="FILE", help="output file")
    add_mission_options(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    loaded = read_mission(args)
    if loaded is None:
        return 2
    plan, items = loaded
    text = to_qgc_plan_text(plan, items) if args.format == "qgc-plan" else to_wpl_text(items)
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as error:
        fail(f"--out {args.out}: cannot write: {error.strerror or error}")
        return 2
    print(f"wrote {len(items)} items to {args.out} ({args.format})")
    return 0
