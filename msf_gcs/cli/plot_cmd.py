"""``msf-gcs plot PLAN.json --out PNG [--flight FLIGHT.jsonl]``: draw a plan file's stages, and the track the
simulator logged (``msf-gcs sim --log``) when given."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from msf_gcs.cli.common import fail
from planners import load_scenario

__all__ = ["register"]


def register(sub: Any) -> None:
    parser = sub.add_parser("plot", help="draw a plan file's stages and, optionally, a flown track")
    parser.add_argument("plan", help="msf-plan/1 file (msf-gcs plan --out)")
    parser.add_argument("--out", required=True, metavar="PNG", help="picture to write")
    parser.add_argument("--flight", metavar="FLIGHT.jsonl", help="simulator log (msf-gcs sim --log)")
    parser.set_defaults(handler=run)


def _read_json(path: str, option: str) -> Any:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise ValueError(f"{option}: cannot read {path!r}: {error.strerror or error}") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{option}: invalid JSON in {path!r} at line {error.lineno}: {error.msg}") from None


def _flown(path: str) -> np.ndarray:
    """The ``pos_enu_m`` of every state record of a simulator log, in order."""
    points = []
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as error:
        raise ValueError(f"--flight: cannot read {path!r}: {error.strerror or error}") from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            raise ValueError(f"--flight: line {number} of {path!r} is not JSON") from None
        position = record.get("pos_enu_m") if isinstance(record, dict) else None
        if isinstance(position, list) and len(position) == 3:
            points.append([float(v) for v in position])
    if not points:
        raise ValueError(f"--flight: {path!r} has no records with pos_enu_m")
    return np.asarray(points)


def run(args: argparse.Namespace) -> int:
    from msf_gcs.plotting import plot_plan

    try:
        doc = _read_json(args.plan, "plan")
        if not isinstance(doc, dict) or doc.get("format") != "msf-plan/1":
            raise ValueError("plan: not an msf-plan/1 file (format)")
        scenario = load_scenario(doc["scenario"])
        stages = {
            name: np.asarray(doc["stages"][f"{name}_enu_m"], dtype=float) for name in ("search", "pruned", "smoothed")
        }
        if args.flight:
            stages["flown"] = _flown(args.flight)
    except KeyError as error:
        fail(f"plan: missing field {error}")
        return 2
    except ValueError as error:
        fail(str(error))
        return 2
    try:
        plot_plan(scenario, stages, args.out, title=f"{scenario.name}: {doc.get('planner', '')}")
    except OSError as error:
        fail(f"--out: cannot write {args.out!r}: {error.strerror or error}")
        return 2
    print(f"wrote {args.out}")
    return 0
