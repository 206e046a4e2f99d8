"""``msf-gcs avoid-bench --scenarios DIR --out DIR``: fly a suite with each avoider (lockstep harness).

Writes ``runs.jsonl`` (one row per episode and avoider), ``summary.json`` and ``summary.md`` (per tier and
avoider: episodes, certified, success, collisions, collisions on certified episodes, timeouts, holds, p5 clearance
to movers, time and length ratios, re-plans) and ``pictures/`` (the first episode of each tier, every avoider).
Resumes a half-finished folder; refuses a folder of another benchmark. Exit 0 when done, 2 on invalid input.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench import BenchFolderError, plot_runs, run_bench, run_episode
from msf_gcs.cli.common import fail
from msf_gcs.flight import available_avoiders
from msf_gcs.suite import SuiteFolderError, load_manifest

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("avoid-bench", help="fly a scenario suite with each avoider and tabulate the outcomes")
    parser.add_argument("--scenarios", required=True, metavar="DIR", help="a suite (msf-gcs scenarios generate)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (new, or the same run to resume)")
    parser.add_argument(
        "--avoiders", default="apf,none,position,orca", help="comma-separated (default: apf,none,position,orca)"
    )
    parser.add_argument("--workers", type=int, default=2, help="processes (2)")
    parser.add_argument("--episodes", metavar="N", type=int, help="only the first N episodes")
    parser.add_argument("--tiers", metavar="LIST", help="only the episodes of these tiers, e.g. T3,T4,T5 (all)")
    parser.add_argument("--loss", type=float, default=0.0, help="MAVLink loss each way, 0-0.5 (0)")
    parser.add_argument("--no-registry", action="store_true", help="every track gets the default radius (1.0 m)")
    parser.add_argument("--no-pictures", action="store_true", help="skip the pictures")
    parser.set_defaults(handler=run)


def _bar(done: int, total: int, started: float) -> None:
    width = 30
    filled = int(width * done / total) if total else width
    elapsed = time.monotonic() - started
    eta = elapsed / max(done, 1) * (total - done) if done else 0.0
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}  {elapsed:5.0f} s  eta {eta:5.0f} s")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    suite = Path(args.scenarios)
    try:
        manifest = load_manifest(suite / "manifest.json")
    except (SuiteFolderError, ValueError, OSError) as error:
        fail(str(error))
        return 2
    avoiders = [a.strip() for a in args.avoiders.split(",") if a.strip()]
    known = available_avoiders()
    skipped = [a for a in avoiders if a not in known]
    unknown = [a for a in skipped if a != "orca"]
    if unknown:
        fail(f"--avoiders: unknown {unknown[0]!r} (known: {', '.join(sorted({*known, 'orca'}))})")
        return 2
    if skipped:
        print("orca skipped: the 'bench' extra (jt-pyrvo23d) is not installed", flush=True)
        avoiders = [a for a in avoiders if a in known]
    if not avoiders or not 1 <= args.workers <= 64 or not 0.0 <= args.loss <= 0.5:
        fail("--avoiders/--workers/--loss: need at least one avoider, 1-64 workers and a loss in [0, 0.5]")
        return 2
    indices = [e["index"] for e in manifest["episodes"]]
    if args.episodes is not None:
        if args.episodes < 1:
            fail(f"--episodes: must be >= 1, got {args.episodes}")
            return 2
        indices = indices[: args.episodes]
    if args.tiers is not None:
        wanted = {t.strip().upper() for t in args.tiers.split(",") if t.strip()}
        known_tiers = {e["tier"] for e in manifest["episodes"]}
        bad = sorted(wanted - known_tiers)
        if not wanted or bad:
            have = ", ".join(sorted(known_tiers))
            fail(f"--tiers: unknown tier {bad[0] if bad else args.tiers!r} (this suite has {have})")
            return 2
        chosen = {e["index"] for e in manifest["episodes"] if e["tier"] in wanted}
        indices = [i for i in indices if i in chosen]
    options = {"avoiders": avoiders, "loss": args.loss, "registry": not args.no_registry, "episodes": indices}
    started = time.monotonic()
    command = "msf-gcs " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else "msf-gcs avoid-bench"
    try:
        summary = run_bench(
            suite, Path(args.out), options, workers=args.workers, progress=lambda d, t, _r: _bar(d, t, started),
            command=command,
        )  # fmt: skip
    except BenchFolderError as error:
        fail(str(error))
        return 2
    sys.stderr.write("\n")
    if not args.no_pictures:
        _pictures(suite, manifest, indices, avoiders, Path(args.out), args.loss, not args.no_registry)
    for name, stats in summary["all"].items():
        print(
            f"{name:<9} episodes {stats['episodes']:4d}  success {stats['success']:4d}  collisions "
            f"{stats['collisions']:4d} (certified {stats['collisions_certified']})  timeouts {stats['timeouts']}  "
            f"holds {stats['holds']}  clamps {stats['limit_clamps']}",
            flush=True,
        )
    print(f"wrote {Path(args.out) / 'summary.md'}", flush=True)
    return 0


def _pictures(
    suite: Path,
    manifest: dict[str, Any],
    indices: list[int],
    avoiders: list[str],
    out: Path,
    loss: float,
    registry: bool,
) -> None:
    seen: set[str] = set()
    for entry in manifest["episodes"]:
        if entry["index"] not in indices or entry["tier"] in seen:
            continue
        seen.add(entry["tier"])
        target = out / "pictures" / f"ep{entry['index']:04d}-{entry['tier']}.png"
        if target.exists():
            continue
        runs = {a: run_episode(suite, entry, manifest, a, loss=loss, registry=registry, keep=True) for a in avoiders}
        plot_runs(
            suite / entry["file"], runs, target, f"episode {entry['index']} ({entry['tier']} {entry['tier_name']})"
        )
