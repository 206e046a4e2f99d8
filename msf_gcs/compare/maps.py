"""Fresh seeded maps of the paper's two static classes, for a generalisation set (nothing tuned to six maps).

- ``paper20``: 20 x 20 x 20 m, 100 obstacles, start (2, 2, 3), goal (19, 19, 10) (the paper's static scene 1);
- ``paper50``: 50 x 50 x 20 m, 500 obstacles, start (2, 2, 3), goal (49, 49, 15) (static scene 2).

Obstacles as in the project's stand-ins for maps 2-6: ground-standing axis-aligned boxes on the metre grid,
footprint 1 or 2 m per side, height 1 m to the map's height, drawn uniformly; a box whose footprint comes within
2 m (horizontally) of the start or the goal is drawn again, so both columns stay clear (the stand-ins' closest box
is 2 m away). The vehicle block is the paper's (r_safe = 0.3 + 0.2 m, max pitch 45 deg, max turn 90 deg).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

__all__ = ["KINDS", "paper_class_map"]

KINDS: dict[str, dict[str, Any]] = {
    "paper20": {"size": (20, 20, 20), "count": 100, "start": [2.0, 2.0, 3.0], "goal": [19.0, 19.0, 10.0]},
    "paper50": {"size": (50, 50, 20), "count": 500, "start": [2.0, 2.0, 3.0], "goal": [49.0, 49.0, 15.0]},
}
_KEEP_OUT_M = 2.0
_HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0}
_VEHICLE = {"radius_m": 0.3, "safety_margin_m": 0.2, "cruise_speed_mps": 2.0, "max_speed_mps": 5.0,
            "min_speed_mps": 0.0, "max_accel_mps2": 3.0, "max_yaw_rate_dps": 90.0, "max_turn_deg": 90.0,
            "max_pitch_deg": 45.0}  # fmt: skip


def _gap_xy(point: list[float], low: np.ndarray, high: np.ndarray) -> float:
    dx = max(low[0] - point[0], 0.0, point[0] - high[0])
    dy = max(low[1] - point[1], 0.0, point[1] - high[1])
    return float(np.hypot(dx, dy))


def paper_class_map(kind: str, seed: int) -> dict[str, Any]:
    """An ``msf-scenario/1`` dict of the class ``kind`` (``paper20`` or ``paper50``) drawn with ``seed``."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    spec = KINDS[kind]
    sx, sy, sz = spec["size"]
    rng = np.random.default_rng(np.random.SeedSequence([seed, sx, spec["count"]]))
    boxes: list[dict[str, Any]] = []
    while len(boxes) < spec["count"]:
        x, y = int(rng.integers(0, sx)), int(rng.integers(0, sy))
        w, d = (int(v) for v in rng.integers(1, 3, size=2))
        low = np.array([x, y], dtype=float)
        high = np.array([min(x + w, sx), min(y + d, sy)], dtype=float)
        if min(_gap_xy(spec["start"], low, high), _gap_xy(spec["goal"], low, high)) < _KEEP_OUT_M:
            continue
        h = int(rng.integers(1, sz + 1))
        boxes.append({"type": "box", "min": [x, y, 0], "max": [int(high[0]), int(high[1]), h]})
    return {
        "format": "msf-scenario/1",
        "name": f"{kind}-s{seed}",
        "note": f"fresh map of the paper's {kind} class (msf-gcs scenarios random --kind {kind} --seed {seed})",
        "frame": "ENU",
        "bounds": {"min": [0.0, 0.0, 0.0], "max": [float(sx), float(sy), float(sz)]},
        "resolution_m": 1.0,
        "start": list(spec["start"]),
        "goal": list(spec["goal"]),
        "home": dict(_HOME),
        "vehicle": copy.deepcopy(_VEHICLE),
        "obstacles": boxes,
    }
