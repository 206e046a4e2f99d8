"""``msf-gcs bench``: planning speed on the paper's maps and a large map, against python-motion-planning."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]

REPO_SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub: Any) -> None:
    parser = sub.add_parser("bench", help="measure planning speed (medians) and compare with python-motion-planning")
    parser.add_argument("--scenarios", default=str(REPO_SCENARIOS), help="folder with paper-map4..6.json")
    parser.add_argument("--runs", type=int, default=21, help="timed runs per configuration (median reported)")
    parser.add_argument("--large-runs", type=int, default=3, help="timed runs on the 200 x 200 x 50 map")
    parser.add_argument("--no-pmp", action="store_true", help="skip the python-motion-planning comparison")
    parser.add_argument(
        "--no-startup",
        action="store_true",
        help="skip the start-up figures (a child process compiling the kernels into an empty cache: a minute)",
    )
    parser.add_argument("--out", metavar="BENCH.json", help="write all figures here")
    parser.set_defaults(handler=run)


def _progress(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from msf_gcs.bench import pmp_rows, run_planning_bench
    from msf_gcs.bench_startup import large_scenario, startup_figures, thread_figures
    from planners import load_scenario

    folder = Path(args.scenarios)
    missing = [n for n in ("paper-map4", "paper-map5", "paper-map6") if not (folder / f"{n}.json").is_file()]
    if missing:
        fail(f"--scenarios: {folder} has no {', '.join(m + '.json' for m in missing)}")
        return 2
    if args.runs < 1 or args.large_runs < 1:
        fail("--runs/--large-runs: must be >= 1")
        return 2
    report: dict[str, Any] = {"python": sys.version.split()[0]}
    report.update(run_planning_bench(folder, runs=args.runs, large_runs=args.large_runs, progress=_progress))
    _progress("two plans one after the other against two threads at once (the kernels release the GIL):")
    map6 = load_scenario(folder / "paper-map6.json")
    report["threads"] = [
        thread_figures(map6, planner=planner, case="paper-map6", repeats=15, progress=_progress)
        for planner in ("astar", "msf-mtpo")
    ] + [thread_figures(large_scenario(42), planner="msf-mtpo", case="random-200x200x50-8000", progress=_progress)]
    if not args.no_startup:
        report["startup"] = startup_figures(folder / "paper-map4.json", progress=_progress)
    if not args.no_pmp:
        try:
            import python_motion_planning  # noqa: F401
        except ImportError:
            _progress("python-motion-planning is not installed (pip install -e '.[bench]'): comparison skipped")
        else:
            report["python_motion_planning"] = pmp_rows(folder, progress=_progress)
    if args.out:
        try:
            Path(args.out).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        except OSError as error:
            fail(f"--out: cannot write {args.out!r}: {error.strerror or error}")
            return 2
    return 0
