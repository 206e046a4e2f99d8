"""Inflection-point correction (paper Sec. 3): drop every turning point that a flyable straight segment makes
redundant.

Corrections adopted from NOTES.md (Sec. 3):

- the turn between direction vectors nu_i and nu_{i+1} sits at vertex p_{i+1} (the paper is off by one);
- the angle threshold is tiny (``turn_threshold_deg``, default 1e-6 deg), or pruning runs over all vertices
  (``candidates="all"``): a threshold above the smallest angle between two moves drops real turns;
- "the segment does not pass through the obstacle" means every point of it keeps r_safe from every true obstacle
  (exact test) and its climb angle respects ``max_pitch_deg``;
- the paper's greedy rule is offered (``method="greedy"``), but the default is the dynamic programme over the
  vertex-visibility graph, which gives the fewest turning points (then the shortest path among those). The
  fewest turns can cost length (measured: 3.3 % on a climb under a 25 deg pitch limit), so by default the DP
  picks the fewest turns among paths at most ``length_slack`` (1 %) longer than the shortest flyable one;
  ``length_slack=inf`` is the pure rule. The slack never buys length with more turning points than the greedy
  rule leaves on the same path: its segment count caps the DP's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.prune_kernel import dp_prune_kernel, greedy_prune_kernel, slide_kernel
from planners.world import CollisionChecker, Points3

__all__ = ["PruneParams", "prune_path", "slide_vertices", "turning_points", "vertex_turns_deg"]

_METHODS = ("dp", "greedy")
_CANDIDATES = ("turns", "all")


@dataclass(frozen=True, kw_only=True)
class PruneParams:
    """Parameters of inflection-point correction.

    Attributes
    ----------
    method
        ``"dp"`` (fewest turns, then shortest; default) or ``"greedy"`` (the paper's rule).
    candidates
        ``"turns"``: the inflection points (turn above the threshold) plus the end points; ``"all"``: every vertex.
    turn_threshold_deg
        A vertex whose direction changes by more than this is an inflection point (paper eq. 9).
    length_slack
        DP only: accept paths up to this fraction longer than the shortest to save turning points.
    pitch_margin_deg
        New segments climb at most ``max_pitch_deg - pitch_margin_deg``, leaving the smoothing room to turn
        between two climbing legs without breaking the limit (the input path's own segments are kept as they are).
    """

    method: str = "dp"
    candidates: str = "turns"
    turn_threshold_deg: float = 1e-6
    length_slack: float = 0.01
    pitch_margin_deg: float = 1.0

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"method: must be one of {_METHODS}, got {self.method!r}")
        if self.candidates not in _CANDIDATES:
            raise ValueError(f"candidates: must be one of {_CANDIDATES}, got {self.candidates!r}")
        if not 0.0 <= self.turn_threshold_deg < 180.0:
            raise ValueError(f"turn_threshold_deg: must be in [0, 180), got {self.turn_threshold_deg!r}")
        if not (isinstance(self.pitch_margin_deg, int | float) and 0.0 <= self.pitch_margin_deg < 90.0):
            raise ValueError(f"pitch_margin_deg: must be in [0, 90), got {self.pitch_margin_deg!r}")
        if not (isinstance(self.length_slack, int | float) and self.length_slack >= 0):
            raise ValueError(f"length_slack: must be a number >= 0 (inf allowed), got {self.length_slack!r}")


def vertex_turns_deg(path_enu_m: Points3) -> npt.NDArray[np.float64]:
    """Turning angle (deg) at each interior vertex, paper eq. 8 with the vertex index corrected; zero-length
    segments count as no turn."""
    d = np.diff(np.asarray(path_enu_m, dtype=np.float64), axis=0)
    norms = np.linalg.norm(d, axis=1)
    if len(d) < 2:
        return np.zeros(0)
    a, b = d[:-1], d[1:]
    na, nb = norms[:-1], norms[1:]
    valid = (na > 1e-12) & (nb > 1e-12)
    cos = np.ones(len(a))
    cos[valid] = np.einsum("ij,ij->i", a[valid], b[valid]) / (na[valid] * nb[valid])
    return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def turning_points(path_enu_m: Points3, threshold_deg: float = 1e-6) -> npt.NDArray[np.int64]:
    """Indices of the interior vertices whose turn exceeds the threshold (the set T of paper Sec. 3)."""
    return np.asarray(np.nonzero(vertex_turns_deg(path_enu_m) > threshold_deg)[0] + 1, dtype=np.int64)


def prune_path(path_enu_m: Points3, checker: CollisionChecker, params: PruneParams) -> Points3:
    """A subsequence of the path's vertices, same end points, every segment flyable, never longer."""
    path = np.ascontiguousarray(path_enu_m, dtype=np.float64)
    if len(path) <= 2:
        return path.copy()
    if params.candidates == "turns":
        index = np.concatenate([[0], turning_points(path, params.turn_threshold_deg), [len(path) - 1]])
    else:
        index = np.arange(len(path))
    candidates = np.ascontiguousarray(path[index])
    w = checker.world
    args = (
        candidates,
        w.r_safe_m,
        _tan_pitch(checker, params.pitch_margin_deg),
        w.origin_m,
        w.resolution_m,
        checker.geo(),
    )
    if params.method == "greedy":
        keep = greedy_prune_kernel(*args)
    else:
        # the greedy rule's segment count caps the DP's, so the length slack never costs turning points against it
        cap = len(greedy_prune_kernel(*args)) - 1 if math.isfinite(params.length_slack) else len(candidates)
        keep = dp_prune_kernel(*args, float(params.length_slack), np.int64(cap))
    return np.asarray(candidates[keep].copy())


def _tan_pitch(checker: CollisionChecker, margin_deg: float) -> float:
    limit = checker.world.max_pitch_deg
    if limit >= 90.0:
        return math.inf
    return math.tan(math.radians(max(limit - margin_deg, 0.5 * limit)))


def slide_vertices(
    path_enu_m: Points3,
    checker: CollisionChecker,
    *,
    passes: int = 3,
    iterations: int = 8,
    pitch_margin_deg: float = 1.0,
) -> Points3:
    """Shorten a flyable polyline by moving each corner towards its neighbours' chord and along its legs while
    the segments stay flyable (an elastic-band tightening; ``prune_kernel.slide_kernel``).

    Pruning keeps corners at grid nodes, so which of several equally short grid paths the search returned
    decides how long the pruned path is (measured: 38.3 m against 40.3 m after pruning two optimal grid paths
    of one climb). Moving corners off the nodes removes most of that. Same vertex count and end points; every
    segment checked; never longer.
    """
    path = np.array(path_enu_m, dtype=np.float64, copy=True)
    if len(path) <= 2:
        return path
    w = checker.world
    return np.asarray(
        slide_kernel(
            path,
            w.r_safe_m,
            _tan_pitch(checker, pitch_margin_deg),
            w.origin_m,
            w.resolution_m,
            checker.geo(),
            passes,
            iterations,
        )
    )
