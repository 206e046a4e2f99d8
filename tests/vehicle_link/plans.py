"""Plan-file fixtures for the ground-link tests."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

FIXTURES = Path(__file__).resolve().parent / "fixtures"
PLAN_300 = FIXTURES / "plan-300.json"
PLAN_6 = FIXTURES / "plan-6.json"
# written by `msf-gcs plan scenarios/paper-map4.json` (planners on main at b2279fb): the real producer's output
PLAN_MAP4_REAL = FIXTURES / "plan-map4-msf-mtpo.json"


def plan_dict(path: Path = PLAN_6) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(path.read_text())
    return copy.deepcopy(data)


def make_plan_dict(n_points: int) -> dict[str, Any]:
    """A msf-plan/1 object for paper-map1 whose path has ``n_points``: an S-curve from start to goal, climbing
    evenly (pitch about 16 deg, turns well under 90 deg, inside the bounds). Not collision-checked: it is for
    the link, which does not care. ``fixtures/plan-300.json`` and ``plan-6.json`` were made with it."""
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2, got {n_points}")
    scenario = json.loads((FIXTURES.parent.parent.parent / "scenarios" / "paper-map1.json").read_text())
    start, goal = scenario["start"], scenario["goal"]
    points = []
    for i in range(n_points):
        t = i / (n_points - 1)
        x = start[0] + (goal[0] - start[0]) * t
        y = start[1] + (goal[1] - start[1]) * t + 2.0 * math.sin(2 * math.pi * t)
        z = start[2] + (goal[2] - start[2]) * t
        points.append([round(x, 4), round(y, 4), round(z, 4)])
    points[0], points[-1] = [float(c) for c in start], [float(c) for c in goal]
    return {
        "format": "msf-plan/1",
        "scenario": scenario,
        "planner": "fixture",
        "status": "exact",
        "home": scenario["home"],
        "vehicle": scenario["vehicle"],
        "path_enu_m": points,
        "waypoints_enu_m": [points[0], points[-1]],
        "stages": {"search_enu_m": points, "pruned_enu_m": [points[0], points[-1]], "smoothed_enu_m": points},
        "metrics": {"length_m": 0.0},
        "timing_ms": {"total": 0.0},
    }
