"""The summary of one flight: outcome, times, flown length, minimum distances, re-plans, setpoint-rate statistics.

All from the ground's point of view (own positions from LOCAL_POSITION_NED, tracks from ADS-B), in vehicle time;
the benchmark judges flights from the simulator's log instead (``msf_gcs.bench_avoid``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from msf_gcs.flight.controller import FlightController

__all__ = ["flight_summary", "setpoint_stats"]


def _round(value: float, digits: int = 3) -> float | None:
    return round(value, digits) if math.isfinite(value) else None


def setpoint_stats(times_s: list[float], period_s: float) -> dict[str, Any]:
    """Rate, longest gap and gaps over three periods of a setpoint stream (send times, vehicle seconds)."""
    if len(times_s) < 2:
        return {"count": len(times_s), "rate_hz": None, "longest_gap_s": None, "gaps_over_3_periods": 0}
    t = np.asarray(times_s)
    gaps = np.diff(t)
    return {
        "count": len(times_s),
        "rate_hz": _round((len(t) - 1) / float(t[-1] - t[0]), 3),
        "longest_gap_s": _round(float(gaps.max()), 4),
        "gaps_over_3_periods": int(np.sum(gaps > 3.0 * period_s + 1e-6)),
    }


def flight_summary(controller: FlightController) -> dict[str, Any]:
    """The JSON-ready summary ``msf-gcs fly --out`` writes."""
    c = controller
    track = np.array([row[1:] for row in c.track_enu if math.isfinite(c.follow_start_s) and row[0] >= c.follow_start_s])
    if math.isfinite(c.follow_end_s) and track.size:
        times = np.array([row[0] for row in c.track_enu if row[0] >= c.follow_start_s])
        track = track[times <= c.follow_end_s]
    flown = float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1))) if len(track) > 1 else 0.0
    stats = c.avoider.stats
    outcome = c.outcome
    follow_s = c.follow_end_s - c.follow_start_s
    return {
        "format": "msf-flight-summary/1",
        "plan": c.plan.name,
        "avoider": c.avoider.name,
        "outcome": {"code": outcome.code, "reason": outcome.reason} if outcome else None,
        "landed_goal_distance_m": _round(c.goal_distance_m),
        "collisions_reported": list(c.collisions),
        "time_s": {
            "takeoff": _round(c.takeoff_s),
            "follow_start": _round(c.follow_start_s),
            "follow_end": _round(c.follow_end_s),
            "landed": _round(c.landed_s),
            "follow": _round(follow_s),
        },
        "path_length_m": round(c.plan.length_m, 3),
        "flown_length_m": round(flown, 3),
        "min_static_m": _round(c.min_static_m),
        "min_dynamic_m": _round(c.min_dynamic_m),
        "replans": stats.replans,
        "replans_failed": stats.replans_failed,
        "stuck_events": stats.stuck,
        "oscillation_events": stats.oscillations,
        "blocked_events": stats.blocked,
        "holds": stats.holds,
        "shield_interventions": stats.shield,
        "replan_ms": {
            "count": len(stats.replan_ms),
            "max": _round(max(stats.replan_ms), 2) if stats.replan_ms else None,
        },
        "setpoints": setpoint_stats(c.setpoint_times, 1.0 / c.config.rate_hz),
    }
