"""The benchmark's tables: per tier and avoider, from the rows of ``runs.jsonl`` (pure functions of the rows)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["markdown", "summarise"]


def _values(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in rows if r.get(key) is not None and math.isfinite(float(r[key]))]


def _pct(values: list[float], q: float) -> float | None:
    return round(float(np.percentile(values, q)), 3) if values else None


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 3) if values else None


def _group(rows: list[dict[str, Any]], r_safe_m: float | None) -> dict[str, Any]:
    outcomes = [r["outcome"] for r in rows]
    certified = [r for r in rows if r["certified"]]
    success = [r for r in rows if r["outcome"] == "success"]
    statics = _values(rows, "min_static_m")
    replanned = [r for r in rows if r["replans"] > 0]
    detections = _values(rows, "first_detection_s")
    blocked = [r for r in rows if r.get("blocking_onset_s") is not None]
    in_time = sum(r.get("detection_latency_s") is not None and r["detection_latency_s"] <= 3.0 for r in blocked)
    n = len(rows)
    collided_certified = sum(r["outcome"] == "collision" for r in certified)
    return {
        "episodes": n,
        "certified": len(certified),
        "success": outcomes.count("success"),
        "success_pct": round(100.0 * outcomes.count("success") / n, 1) if n else None,
        "collisions": outcomes.count("collision"),
        "collisions_certified": collided_certified,
        "collisions_before_departure": sum(bool(r.get("collided_before_departure")) for r in rows),
        "collision_pct_certified": round(
            100.0 * sum(r["outcome"] == "collision" for r in certified) / len(certified), 1
        )
        if certified
        else None,
        "timeouts": outcomes.count("timeout"),
        "holds": outcomes.count("hold"),
        "failed": outcomes.count("failed"),
        "p5_clearance_movers_m": _pct(_values(rows, "min_clearance_dyn_m"), 5),
        "median_time_ratio": _median(_values(success, "time_ratio")),
        "median_length_ratio": _median(_values(success, "length_ratio")),
        "replans": sum(r["replans"] for r in rows),
        "episodes_replanned": len(replanned),
        "recovered_after_replan": sum(r["outcome"] == "success" for r in replanned),
        "episodes_detected": len(detections),
        # a mover standing on the path ahead (from the truth), and a stuck/oscillation/blocked event within 3 s of it
        "episodes_blocked": len(blocked),
        "detections_within_3s": in_time,
        "detections_within_3s_of_follow_start": sum(d <= 3.0 for d in detections),
        "blocked_detected_3s": f"{in_time}/{len(blocked)}" if blocked else None,
        "false_alarms_stuck_oscillation": sum(r["stuck"] + r["oscillations"] for r in rows),
        "limit_clamps": sum(r["limit_clamps"] for r in rows),
        "geofence_breaches": sum(r["geofence_breaches"] for r in rows),
        "failsafes": sum(r["failsafes"] for r in rows),
        "min_static_m": round(min(statics), 3) if statics else None,
        "static_below_r_safe_minus_5cm": sum(s < r_safe_m - 0.05 for s in statics) if r_safe_m is not None else None,
        "setpoint_gaps_over_3_periods": sum(int(r["setpoints"]["gaps_over_3_periods"]) for r in rows),
    }


def summarise(rows: Iterable[dict[str, Any]], r_safe_m: float | None = 0.5) -> dict[str, Any]:
    """``{"by_tier": {tier: {avoider: stats}}, "all": {avoider: stats}}``."""
    table: dict[str, dict[str, list[dict[str, Any]]]] = {}
    every: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        table.setdefault(row["tier"], {}).setdefault(row["avoider"], []).append(row)
        every.setdefault(row["avoider"], []).append(row)
    return {
        "by_tier": {
            tier: {name: _group(group, r_safe_m) for name, group in sorted(avoiders.items())}
            for tier, avoiders in sorted(table.items())
        },
        "all": {name: _group(group, r_safe_m) for name, group in sorted(every.items())},
    }


_COLUMNS = (
    ("episodes", "episodes"),
    ("certified", "certified"),
    ("success", "success"),
    ("collisions", "collisions"),
    ("collisions_certified", "coll. certified"),
    ("collisions_before_departure", "coll. before departure"),
    ("timeouts", "timeouts"),
    ("holds", "holds"),
    ("p5_clearance_movers_m", "p5 clearance m"),
    ("median_time_ratio", "time ratio"),
    ("median_length_ratio", "length ratio"),
    ("replans", "re-plans"),
    ("blocked_detected_3s", "blocked: detected <= 3 s"),
    ("limit_clamps", "clamps"),
    ("geofence_breaches", "fence"),
    ("min_static_m", "min static m"),
)


def markdown(summary: dict[str, Any], tier_names: dict[str, str], command: str) -> str:
    """``summary.md``: one table, a row per tier and avoider."""
    head = "| tier | avoider | " + " | ".join(title for _, title in _COLUMNS) + " |"
    rule = "|" + "---|" * (len(_COLUMNS) + 2)
    lines = ["# Avoidance benchmark", "", f"`{command}`", "", head, rule]
    for tier, avoiders in summary["by_tier"].items():
        for name, stats in avoiders.items():
            cells = ["" if stats[key] is None else str(stats[key]) for key, _ in _COLUMNS]
            lines.append(f"| {tier} {tier_names.get(tier, '')} | {name} | " + " | ".join(cells) + " |")
    for name, stats in summary["all"].items():
        cells = ["" if stats[key] is None else str(stats[key]) for key, _ in _COLUMNS]
        lines.append(f"| all | {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Outcomes from the truth (mover centres from `planners.dynamic`, exact static distances), not from what the",
        "ground believed. time/length ratios: median over successful episodes, flown from departure to the goal,",
        "against the nominal trajectory (the plan at cruise speed). p5 clearance: 5th percentile over episodes of the",
        "smallest vehicle-surface to mover-surface distance. coll. before departure: contacts during the vertical",
        "take-off or the hover at the start, before any avoider flies (counted in collisions too). blocked: detected",
        "<= 3 s: episodes in which a mover stood on the path ahead (slower than 0.5 m/s, from the truth) and a stuck,",
        "oscillation or blocked event came at most 3 s after it first did (or before it).",
        "",
    ]
    return "\n".join(lines)
