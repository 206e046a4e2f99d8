"""A variant of the avoider's parameters on a suite's episodes, paired with an ``avoid-bench`` run of the defaults
(run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.avoid_variant --scenarios DIR --tiers T4,T5 \
        --set lag_inflate_s=0.25 --base BENCH/runs.jsonl --out variant.jsonl [--indices 4,51,98]

Flies the chosen episodes with ``apf`` and ``ApfParams`` overridden by every ``--set NAME=VALUE`` (the lockstep
harness of ``avoid-bench``: deterministic), writes one ``avoid-bench`` row per episode, and prints per tier the
certified successes, certified collisions, timeouts and tracks below r_safe - 5 cm beside those of the same
episodes in ``--base`` (an ``avoid-bench`` ``runs.jsonl`` of the defaults, or gzipped), and the outcomes that changed.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench.episode import run_episode
from planners.apf import ApfParams


def _fly(suite: Path, manifest: dict[str, Any], overrides: dict[str, Any], entry: dict[str, Any]) -> dict[str, Any]:
    return run_episode(suite, entry, manifest, "apf", params=replace(ApfParams(), **overrides)).row


def _value(default: object, text: str) -> object:
    """``text`` as the type of the field's default (a flag: 1/0, true/false, on/off)."""
    if isinstance(default, bool):
        if text.lower() not in ("1", "0", "true", "false", "on", "off"):
            raise ValueError(text)
        return text.lower() in ("1", "true", "on")
    if isinstance(default, int):
        return int(text)
    if isinstance(default, float):
        return float(text)
    return text


def _figures(rows: list[dict[str, Any]]) -> str:
    certified = [r for r in rows if r["certified"]]
    success = sum(r["outcome"] == "success" for r in certified)
    collisions = sum(r["outcome"] == "collision" for r in certified)
    timeouts = sum(r["outcome"] == "timeout" for r in rows)
    below = sum(1 for r in rows if r["min_static_m"] is not None and r["min_static_m"] < 0.45)
    return f"success {success}/{len(certified)}, collisions {collisions}, timeouts {timeouts}, below 0.45 m {below}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenarios", type=Path, required=True)
    parser.add_argument("--tiers", default="T0,T1,T2,T3,T4,T5,T6")
    parser.add_argument("--indices", help="only these episode indices (comma-separated)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="an ApfParams field")
    parser.add_argument("--base", type=Path, help="avoid-bench runs.jsonl of the defaults on the same suite")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--episodes", type=int, help="only the first N episodes of the suite")
    parser.add_argument("--files", type=Path, help="only the episodes listed in this file (one index a line)")
    args = parser.parse_args()
    defaults = ApfParams()
    overrides: dict[str, Any] = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if not hasattr(defaults, name):
            print(f"--set {item}: no ApfParams field {name!r}", file=sys.stderr)
            return 2
        try:
            overrides[name] = _value(getattr(defaults, name), value)
        except ValueError:
            print(f"--set {item}: {value!r} is not a {type(getattr(defaults, name)).__name__}", file=sys.stderr)
            return 2
    manifest = json.loads((args.scenarios / "manifest.json").read_text())
    tiers = set(args.tiers.split(","))
    episodes = [e for e in manifest["episodes"] if e["tier"] in tiers]
    if args.episodes is not None:
        episodes = [e for e in episodes if e["index"] < args.episodes]
    if args.files is not None:
        wanted = {int(line) for line in args.files.read_text().split()}
        episodes = [e for e in episodes if e["index"] in wanted]
    if args.indices:
        try:
            wanted = {int(i) for i in args.indices.split(",")}
        except ValueError:
            print(f"--indices: must be comma-separated integers, got {args.indices!r}", file=sys.stderr)
            return 2
        episodes = [e for e in episodes if e["index"] in wanted]
    rows = []
    fly = partial(_fly, args.scenarios, manifest, overrides)
    with ProcessPoolExecutor(args.workers) as pool, args.out.open("w") as out:
        for done, row in enumerate(pool.map(fly, episodes, chunksize=2), 1):
            out.write(json.dumps(row) + "\n")
            rows.append(row)
            print(f"\r{done}/{len(episodes)} episodes", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    base = {}
    if args.base is not None:
        text = gzip.decompress(args.base.read_bytes()).decode() if args.base.suffix == ".gz" else args.base.read_text()
        base = {r["index"]: r for r in map(json.loads, text.splitlines()) if r["avoider"] == "apf"}
    for tier in sorted({r["tier"] for r in rows}):
        mine = [r for r in rows if r["tier"] == tier]
        print(f"{tier} {overrides}: {_figures(mine)}")
        paired = [base[r["index"]] for r in mine if r["index"] in base]
        if len(paired) == len(mine):
            print(f"{tier} defaults: {_figures(paired)}")
            changes = Counter(
                f"{base[r['index']]['outcome']} -> {r['outcome']}"
                for r in mine
                if base[r["index"]]["outcome"] != r["outcome"]
            )
            print(f"{tier} changed: {dict(changes)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
