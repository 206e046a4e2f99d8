"""The plan file ``msf-plan/1``: what ``msf-gcs plan`` writes and the mission, export and simulator tools read.

Keys (keep them: other tools rely on these names): ``format``, ``scenario`` (the full ``msf-scenario/1`` object
the plan was made for), ``planner``, ``params``, ``status``, ``home``, ``vehicle``, ``path_enu_m`` (the flyable
path, start to goal), ``waypoints_enu_m`` (corner points after correction), ``stages`` (``search_enu_m``,
``pruned_enu_m``, ``smoothed_enu_m``), ``metrics``, ``timing_ms``, ``violations`` (the end check's findings;
empty for a plan that respects every limit) and ``grid`` (the lattice the path was found on). Positions are
ENU metres relative to ``home``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners import PlanResult, Scenario, scenario_to_dict

__all__ = ["FORMAT", "plan_to_dict", "write_plan"]

FORMAT = "msf-plan/1"


def _points(points: npt.NDArray[np.float64]) -> list[list[float]]:
    return [[float(v) for v in p] for p in np.asarray(points, dtype=np.float64).reshape(-1, 3)]


def plan_to_dict(result: PlanResult, scenario: Scenario, params: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready ``msf-plan/1`` document of a plan."""
    scenario_doc = scenario_to_dict(scenario)
    m = result.metrics
    metrics: dict[str, Any] = {
        "length_m": m.length_m if m else None,
        "turning_points": m.turning_points if m else None,
        "total_turn_deg": m.total_turn_deg if m else None,
        "height_std_m": m.height_std_m if m else None,
        "min_clearance_m": m.min_clearance_m if m else None,
        "max_vertex_turn_deg": m.max_vertex_turn_deg if m else None,
        "max_pitch_deg": m.max_pitch_deg if m else None,
        "expansions": result.expansions,
    }
    return {
        "format": FORMAT,
        "scenario": scenario_doc,
        "planner": result.planner,
        "params": params,
        "status": result.status.value,
        "home": scenario_doc["home"],
        "vehicle": scenario_doc["vehicle"],
        "path_enu_m": _points(result.path_enu_m),
        "waypoints_enu_m": _points(result.waypoints_enu_m),
        "stages": {
            "search_enu_m": _points(result.stages["search"]),
            "pruned_enu_m": _points(result.stages["pruned"]),
            "smoothed_enu_m": _points(result.stages["smoothed"]),
        },
        "metrics": metrics,
        "timing_ms": {k: round(v, 3) for k, v in result.timing_ms.items()},
        "violations": list(result.violations),
        "grid": dict(result.grid),
    }


def write_plan(path: str | Path, document: dict[str, Any]) -> None:
    """Write a plan document as JSON (raises ``OSError`` when the file cannot be written)."""
    Path(path).write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
