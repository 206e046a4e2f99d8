"""``msf-gcs scenarios generate --seed S --count N --out DIR [--workers K] [--maps DIR]``: a seeded suite of
avoidance episodes (``msf_gcs.suite``): one ``msf-scenario/1`` file per episode plus ``manifest.json``.

An interrupted run is resumed by the same command; a folder holding another suite is refused. Exit codes: 0 done,
2 invalid options or folder, 130 interrupted (what is written stays, the same command resumes).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from msf_gcs.cli.common import fail

__all__ = ["register"]

REPO_SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def register(sub: Any) -> None:
    parser = sub.add_parser("generate", help="write a seeded suite of certified avoidance episodes")
    parser.add_argument("--seed", type=int, required=True, help="suite seed (episodes are a function of seed, index)")
    parser.add_argument("--count", type=int, required=True, help="number of episodes (tiers in fixed proportions)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (new, or the same suite to resume)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes (default: 2)")
    parser.add_argument("--maps", default=str(REPO_SCENARIOS), help="folder with paper-map1, 4, 5, 6 .json")
    parser.set_defaults(handler=run)


def _minutes(seconds: float) -> str:
    return f"{int(seconds // 60)}m{int(seconds % 60):02d}s"


class _Printer:
    """At most one progress line per second (and the last one)."""

    def __init__(self) -> None:
        self._last = -1.0

    def __call__(self, progress: Any) -> None:
        now = time.monotonic()
        if now - self._last < 1.0 and progress.done < progress.total:
            return
        self._last = now
        e = progress.entry
        rate = progress.done / max(progress.elapsed_s, 1e-9)
        left = (progress.total - progress.done) / max(rate, 1e-9)
        flags = ("certified" if e["certified"] else e["certificate"]["status"]) + (
            ", nominal collides" if e["nominal_collides"] else ", nominal clear"
        )
        print(
            f"[{progress.done:>5}/{progress.total}] {e['file']:<34} {flags:<29} | {rate:5.2f} ep/s, "
            f"elapsed {_minutes(progress.elapsed_s)}, left ~{_minutes(left)}",
            flush=True,
        )


def run(args: argparse.Namespace) -> int:
    from msf_gcs.suite.runner import generate_suite, read_maps
    from msf_gcs.suite.store import SuiteFolder, SuiteFolderError

    if args.count < 1:
        fail(f"--count: must be >= 1, got {args.count}")
        return 2
    if not 0 <= args.seed < 2**63:
        fail(f"--seed: must be in [0, 2^63), got {args.seed}")
        return 2
    if args.workers < 1:
        fail(f"--workers: must be >= 1, got {args.workers}")
        return 2
    try:
        maps = read_maps(Path(args.maps))
        folder = SuiteFolder(Path(args.out), args.seed, args.count)
    except (SuiteFolderError, ValueError) as error:
        fail(str(error))
        return 2
    except OSError as error:
        fail(f"--out: cannot write into {args.out!r}: {error.strerror or error}")
        return 2
    if folder.complete:
        print(f"{args.out}: the suite (seed {args.seed}, {args.count} episodes) is already complete")
        return 0
    todo = folder.todo()
    if folder.done:
        print(f"{args.out}: resuming, {len(folder.done)} of {args.count} episodes already written", flush=True)
    print(f"generating {len(todo)} episodes with {args.workers} worker(s) ...", flush=True)
    start = time.monotonic()
    try:
        generate_suite(folder, maps, workers=args.workers, progress=_Printer())
    except KeyboardInterrupt:
        fail(f"interrupted: {len(folder.done)} of {args.count} episodes written; run the same command to resume")
        return 130
    except OSError as error:
        fail(f"--out: cannot write into {args.out!r}: {error.strerror or error}")
        return 2
    manifest = folder.finish()
    print(f"wrote {args.count} episodes and {Path(args.out) / 'manifest.json'} in {_minutes(time.monotonic() - start)}")
    for tier in manifest["tiers"]:
        print(
            f"  {tier['key']} {tier['name']:<16} {tier['episodes']:>4} episodes, certified {tier['certified']:>4}, "
            f"nominal trajectory collides in {tier['nominal_collides']:>4}"
        )
    return 0
