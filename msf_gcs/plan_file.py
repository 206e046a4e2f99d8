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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners import PlanResult, Scenario, scenario_to_dict

__all__ = ["FORMAT", "ScenarioText", "plan_to_dict", "plan_to_json", "write_plan"]

FORMAT = "msf-plan/1"


def _points(points: npt.NDArray[np.float64]) -> list[list[float]]:
    rows: list[list[float]] = np.asarray(points, dtype=np.float64).reshape(-1, 3).tolist()
    return rows


@dataclass(frozen=True)
class ScenarioText:
    """A scenario's part of every plan document made for it, encoded once: the ``scenario`` object as compact
    JSON text, and its ``home`` and ``vehicle`` (for a service that plans one scenario many times)."""

    json: str
    home: dict[str, Any]
    vehicle: dict[str, Any]

    @classmethod
    def of(cls, scenario: Scenario) -> ScenarioText:
        document = scenario_to_dict(scenario)
        return cls(_compact(document), document["home"], document["vehicle"])


def _compact(document: Any) -> str:
    return json.dumps(document, separators=(",", ":"), allow_nan=False)


def plan_to_dict(result: PlanResult, scenario: Scenario, params: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready ``msf-plan/1`` document of a plan."""
    scenario_doc = scenario_to_dict(scenario)
    return {"format": FORMAT, "scenario": scenario_doc, **_plan_keys(result, params, scenario_doc)}


def plan_to_json(result: PlanResult, scenario: ScenarioText, params: dict[str, Any]) -> str:
    """``plan_to_dict`` as compact JSON text, the same bytes as ``json.dumps(plan_to_dict(...),
    separators=(",", ":"))``, with the scenario's text encoded once (for the paper maps' 500 boxes the scenario
    is 30 kB of the 35 kB and took 1 ms of the 1.2 ms an encoding cost)."""
    rest = _compact(_plan_keys(result, params, {"home": scenario.home, "vehicle": scenario.vehicle}))
    return f'{{"format":{_compact(FORMAT)},"scenario":{scenario.json},{rest[1:]}'


def _plan_keys(result: PlanResult, params: dict[str, Any], scenario_doc: dict[str, Any]) -> dict[str, Any]:
    """The keys after ``format`` and ``scenario``, in their order."""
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
