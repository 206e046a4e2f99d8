"""``msf-gcs compare``: MSF-MTPO against the paper's baselines and peers on maps, with statistics and pictures.

Exit 0 when the comparison ran (whatever the baselines achieved), 2 on invalid input.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("compare", help="compare MSF-MTPO with the paper's baselines and peers (tables, figures)")
    parser.add_argument("--maps", nargs="+", required=True, metavar="FILE", help="msf-scenario/1 files")
    parser.add_argument(
        "--methods", default="all", help="'all', 'paper', 'fast' (all but the 10 s planners) or a comma-separated list"
    )
    parser.add_argument("--seeds", type=int, default=30, help="seeds per stochastic method (default 30)")
    parser.add_argument("--nfe", type=int, default=20_000, help="evaluations per optimiser run, samples per RRT run")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: the CPU count)")
    where.add_argument("--scheduler", metavar="ADDR", help="run on this Dask scheduler (tcp://host:port)")
    parser.add_argument("--no-figures", action="store_true", help="skip the pictures")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (resumed if it has runs)")
    parser.set_defaults(handler=run)


def _methods(text: str) -> list[str] | None:
    from msf_gcs.compare import METHODS, methods_available

    available = methods_available()
    if text == "all":
        return list(available)
    if text == "paper":
        return [m for m in available if METHODS[m].group == "paper"]
    if text == "fast":
        return [m for m in available if not m.endswith("-10s")]
    names = [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if n not in METHODS:
            fail(f"--methods: unknown method {n!r} (known: {', '.join(METHODS)})")
            return None
        if n not in available:
            fail(f"--methods: {n} needs an optional library (pip install -e '.[compare]')")
            return None
    return names


def _progress(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from msf_gcs.compare import run_comparison
    from msf_gcs.compare.runner import warm_up
    from msf_gcs.compute import make_executor

    maps = [Path(p) for p in args.maps]
    missing = [str(p) for p in maps if not p.is_file()]
    if missing:
        fail(f"--maps: no such file {missing[0]!r}")
        return 2
    if args.seeds < 1 or args.nfe < 1 or (args.workers is not None and args.workers < 1):
        fail("--seeds/--nfe/--workers: must be >= 1")
        return 2
    methods = _methods(args.methods)
    if methods is None:
        return 2
    try:
        executor = make_executor(workers=args.workers, scheduler=args.scheduler, initializer=warm_up)
    except (ValueError, ImportError) as error:
        fail(str(error))
        return 2
    command = "msf-gcs " + shlex.join(sys.argv[1:]) if sys.argv[0].endswith("msf-gcs") else "msf-gcs compare"
    try:
        run_comparison(maps, methods, seeds=args.seeds, nfe=args.nfe, out_dir=Path(args.out), executor=executor,
                       progress=_progress, command=command, figures=not args.no_figures)  # fmt: skip
    except ValueError as error:
        fail(str(error))
        return 2
    except BrokenProcessPool:
        fail(f"a worker process died; the finished runs are in {args.out}: run the same command to resume")
        return 1
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    return 0
