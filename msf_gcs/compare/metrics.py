"""The one metric function of the comparison: every method's path is measured by ``run_row``.

- ``success``: the plan is ``exact``, i.e. the pipeline's end check found no violation (bounds, clearance against
  the true shapes, pitch, turn);
- J1-J4 of the paper (eqs. 38-41, with the corrections of ``planners.metrics``): ``length_m``, ``height_std_m``,
  ``total_turn_deg``, ``safety_cost`` (1 / minimum clearance);
- turning points of the flown polyline at three thresholds, ``tp0`` (> 1e-3 deg, the project's rule), ``tp5``
  and ``tp15`` (> 5 and > 15 deg: the chord vertices of an arc or a densely sampled curve are not turns);
  ``turning_points`` is the project's count on the waypoint polyline;
- ``max_vertex_turn_deg``, ``max_pitch_deg``, ``time_ms`` (the planner's total, world building included),
  ``work`` (expansions, samples, motion checks or objective evaluations).

Infeasible runs keep their metrics (a best-effort length, flagged by ``success``) and are left out of the quality
statistics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planners import PlanResult
from planners.inflection import turning_points

__all__ = ["TP_THRESHOLDS_DEG", "run_row"]

TP_THRESHOLDS_DEG = {"tp0": 1e-3, "tp5": 5.0, "tp15": 15.0}
_TRACE_POINTS = 100
_PATH_METRICS = ("length_m", "height_std_m", "total_turn_deg", "safety_cost", "min_clearance_m", "turning_points",
                 "max_vertex_turn_deg", "max_pitch_deg", *TP_THRESHOLDS_DEG)  # fmt: skip


def _downsample(trace: np.ndarray) -> list[list[float]]:
    if len(trace) > _TRACE_POINTS:
        keep = np.unique(np.linspace(0, len(trace) - 1, _TRACE_POINTS).round().astype(int))
        trace = trace[keep]
    return [[int(n), round(float(f), 6)] for n, f in trace]


def run_row(result: PlanResult, *, time_ms: float | None = None) -> dict[str, Any]:
    """The metrics of one plan as a JSON-ready dict (``None`` where a plan has no path)."""
    m = result.metrics
    row: dict[str, Any] = {
        "status": result.status.value,
        "success": result.ok,
        "violations": list(result.violations),
        "time_ms": round(float(result.timing_ms["total"] if time_ms is None else time_ms), 3),
        "work": int(result.expansions),
    }
    if m is None:
        row.update({k: None for k in _PATH_METRICS})
        row["path"] = []
    else:
        path = result.path_enu_m
        row.update(
            {
                "length_m": round(m.length_m, 6),
                "height_std_m": round(m.height_std_m, 6),
                "total_turn_deg": round(m.total_turn_deg, 4),
                "safety_cost": round(m.safety_cost, 6) if math.isfinite(m.safety_cost) else None,
                "min_clearance_m": round(m.min_clearance_m, 6),
                "turning_points": m.turning_points,
                "max_vertex_turn_deg": round(m.max_vertex_turn_deg, 4),
                "max_pitch_deg": round(m.max_pitch_deg, 4),
                **{k: len(turning_points(path, t)) for k, t in TP_THRESHOLDS_DEG.items()},
                "path": np.round(path, 4).tolist(),
            }
        )
    row["convergence"] = _downsample(result.convergence)
    return row
