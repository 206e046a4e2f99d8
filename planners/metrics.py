"""Path quality metrics of paper Sec. 7 (eqs. 38-43), with the corrections of NOTES.md (Sec. 7).

- J1: length (sum over the segments that exist; eq. 38 indexes past the end).
- J2: standard deviation of the height along the path resampled every 0.1 m (eq. 39).
- J3: total turning angle of the path resampled every 0.1 m (eq. 40), so that it does not depend on how the
  path happens to be sampled; reported beside the number of turning points of the waypoint polyline.
- J4: 1 / minimum clearance, the exact distance from the path's segments to the static obstacles (ground
  excluded). Exact segment distances bound the clearance of every point, finer than sampling every 0.05 m.
- J: eq. 42 normalises each cost by its sum over the compared plans, so J is relative to the comparison set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.inflection import turning_points, vertex_turns_deg
from planners.world import CollisionChecker, Points3

__all__ = ["PathMetrics", "max_vertex_turn_deg", "measure_path", "normalised_costs", "resample_by_arc_length"]


@dataclass(frozen=True, kw_only=True)
class PathMetrics:
    """Metrics of one path (lengths in m, angles in deg)."""

    length_m: float
    height_std_m: float
    total_turn_deg: float
    min_clearance_m: float
    turning_points: int
    max_vertex_turn_deg: float
    max_pitch_deg: float
    expansions: int

    @property
    def safety_cost(self) -> float:
        """J4 = 1 / minimum clearance (inf when the path touches an obstacle)."""
        return math.inf if self.min_clearance_m <= 0 else 1.0 / self.min_clearance_m


def resample_by_arc_length(path_enu_m: Points3, step_m: float) -> Points3:
    """Points every ``step_m`` along the polyline, plus its last point."""
    path = np.asarray(path_enu_m, dtype=np.float64)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return path[:1].copy()
    stations = np.append(np.arange(0.0, s[-1], step_m), s[-1])
    return np.stack([np.interp(stations, s, path[:, k]) for k in range(3)], axis=1)


def _max_pitch_deg(path: Points3) -> float:
    d = np.diff(path, axis=0)
    if len(d) == 0:
        return 0.0
    horizontal = np.hypot(d[:, 0], d[:, 1])
    return float(np.degrees(np.max(np.arctan2(np.abs(d[:, 2]), horizontal))))


def max_vertex_turn_deg(path_enu_m: Points3, min_segment_m: float = 1e-6) -> float:
    """The sharpest turn (deg) of a polyline at any vertex, with segments shorter than ``min_segment_m`` merged
    into the next: a vanishing segment would otherwise count as no turn at either end and hide the corner."""
    path = np.asarray(path_enu_m, dtype=np.float64)
    if len(path) < 3:
        return 0.0
    if np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) >= 2.0 * min_segment_m):
        turns = vertex_turns_deg(path)  # nothing to merge: the loop below would keep every point
        return float(np.max(turns)) if len(turns) else 0.0
    kept = [path[0]]
    for point in path[1:]:
        if float(np.linalg.norm(point - kept[-1])) >= min_segment_m:
            kept.append(point)
    if len(kept) > 1 and float(np.linalg.norm(path[-1] - kept[-1])) > 0.0:
        kept[-1] = path[-1]
    turns = vertex_turns_deg(np.asarray(kept))
    return float(np.max(turns)) if len(turns) else 0.0


_MAX_SAMPLES = 100_000  # resampling every 0.1 m, coarser beyond 10 km: a 1000 km path must not take 1e7 points


def measure_path(
    path_enu_m: Points3, waypoints_enu_m: Points3, checker: CollisionChecker, *, expansions: int = 0
) -> PathMetrics:
    """Metrics of a flyable path and of its waypoint polyline (turning points)."""
    path = np.asarray(path_enu_m, dtype=np.float64)
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    fine = resample_by_arc_length(path, max(0.1, length / _MAX_SAMPLES))
    clearance, _, _ = checker.path_clearance(path)
    return PathMetrics(
        length_m=length,
        height_std_m=float(np.std(fine[:, 2])),
        total_turn_deg=float(np.sum(vertex_turns_deg(fine))),
        min_clearance_m=clearance,
        turning_points=len(turning_points(waypoints_enu_m, 1e-3)),
        max_vertex_turn_deg=max_vertex_turn_deg(path),
        max_pitch_deg=_max_pitch_deg(path),
        expansions=expansions,
    )


def normalised_costs(
    metrics: Sequence[PathMetrics], weights: tuple[float, float, float, float] = (0.25, 0.25, 0.25, 0.25)
) -> npt.NDArray[np.float64]:
    """Paper eqs. 42-43: each of J1..J4 divided by its sum over the compared plans, then weighted."""
    if len(weights) != 4 or any(w < 0 for w in weights) or not math.isclose(sum(weights), 1.0):
        raise ValueError(f"weights: must be 4 non-negative numbers summing to 1, got {weights!r}")
    raw = np.array([[m.length_m, m.height_std_m, m.total_turn_deg, m.safety_cost] for m in metrics], dtype=np.float64)
    sums = raw.sum(axis=0)
    share = np.divide(raw, sums, out=np.zeros_like(raw), where=sums > 0)
    return np.asarray(share @ np.asarray(weights))
