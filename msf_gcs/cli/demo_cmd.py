"""``msf-gcs demo``: the main job; plans the paper's maps, writes plots, plan files and a summary table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]

REPO_SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub: Any) -> None:
    parser = sub.add_parser("demo", help="plan the paper's maps with every planner; plots and a summary table")
    parser.add_argument("--scenarios", default=str(REPO_SCENARIOS), help="folder with paper-map1..6.json")
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from msf_gcs.demo import MAPS, run_demo

    folder = Path(args.scenarios)
    missing = [m for m in MAPS if not (folder / f"{m}.json").is_file()]
    if missing:
        fail(f"--scenarios: {folder} has no {', '.join(m + '.json' for m in missing)}")
        return 2
    out = Path(args.out)
    try:
        rows = run_demo(folder, out, progress=lambda line: print(line, flush=True))
    except OSError as error:
        fail(f"--out: cannot write into {str(out)!r}: {error.strerror or error}")
        return 2
    print(f"wrote {len(rows)} plans, their plots and {out / 'summary.md'}")
    print((out / "summary.md").read_text(encoding="utf-8"))
    return 0
