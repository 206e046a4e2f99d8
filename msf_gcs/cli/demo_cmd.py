"""``msf-gcs demo``: the main job. By default the service end to end (simulator + service in this process, plan
``paper-dynamic`` through the REST API, fly it in mission mode and in offboard-apf mode, results in ``--out``);
``--maps`` plans the paper's six maps with every planner instead (plots, plan files and a summary table)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]

REPO_SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub: Any) -> None:
    parser = sub.add_parser("demo", help="plan and fly paper-dynamic through the service (--maps: the 6-map table)")
    parser.add_argument("--scenarios", default=str(REPO_SCENARIOS), help="folder with paper-map1..6.json")
    parser.add_argument("--maps", action="store_true", help="plan the paper's six maps with every planner instead")
    parser.add_argument("--scenario", default=None, help="scenario to fly (default: paper-dynamic in --scenarios)")
    parser.add_argument("--speedup", type=float, default=5.0, help="simulator speedup for the flights (default 5)")
    parser.add_argument(
        "--modes", default="mission,offboard-apf", help="flight modes to fly, in order (default mission,offboard-apf)"
    )
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if not args.maps:
        return _run_service(args)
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


def _run_service(args: argparse.Namespace) -> int:
    from msf_gcs.service_demo import MODES, run_service_demo

    scenario = Path(args.scenario) if args.scenario else Path(args.scenarios) / "paper-dynamic.json"
    if not scenario.is_file():
        fail(f"--scenario: no file {str(scenario)!r}")
        return 2
    if not 0.1 <= args.speedup <= 50:
        fail(f"--speedup: must be in [0.1, 50], got {args.speedup:g}")
        return 2
    modes = tuple(m.strip() for m in args.modes.split(",") if m.strip())
    unknown = [m for m in modes if m not in MODES]
    if not modes or unknown or len(set(modes)) != len(modes):
        fail(f"--modes: a comma-separated list of distinct modes from {', '.join(MODES)}, got {args.modes!r}")
        return 2
    out = Path(args.out)
    try:
        summary = run_service_demo(
            scenario, out, speedup=args.speedup, modes=modes, progress=lambda line: print(line, flush=True)
        )
    except OSError as error:
        fail(f"--out: cannot write into {str(out)!r}: {error.strerror or error}")
        return 2
    except RuntimeError as error:
        fail(str(error))
        return 1
    print((out / "summary.md").read_text(encoding="utf-8"))
    files = ", ".join(f"flight-{m}.json|png, sim-{m}.jsonl" for m in modes)
    print(f"wrote {out}/plan.json, plan.png, {files}, summary.md|json ({summary['demo_wall_s']:.0f} s)")
    return 0 if all(row["state"] == "landed" for row in summary["flights"]) else 1
