"""``msf-gcs scenarios random --kind paper20|paper50 --seed S [--out FILE]``: a fresh seeded map of one of the
paper's static classes (``msf_gcs.compare.maps``), written to FILE or printed. Exit 0, or 2 on invalid input."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail
from msf_gcs.compare.maps import KINDS, paper_class_map
from planners import load_scenario

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("random", help="a fresh seeded map of the paper's 20 m or 50 m class")
    parser.add_argument("--kind", required=True, choices=sorted(KINDS), help="map class")
    parser.add_argument("--seed", required=True, type=int, help="generator seed (>= 0)")
    parser.add_argument("--out", metavar="FILE", help="write here (default: print)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    try:
        scenario = paper_class_map(args.kind, args.seed)
        load_scenario(scenario)  # the format's own validation (start and goal clear, in bounds)
    except ValueError as error:
        fail(str(error))
        return 2
    text = json.dumps(scenario, indent=1) + "\n"
    if not args.out:
        print(text, end="")
        return 0
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as error:
        fail(f"--out: cannot write {args.out!r}: {error.strerror or error}")
        return 2
    print(f"wrote {args.out}: {scenario['name']}, {len(scenario['obstacles'])} obstacles")
    return 0
