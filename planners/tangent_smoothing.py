"""Local tangent-circle smoothing (paper Sec. 4) in 3-D: a circular fillet at each corner of the pruned path.

Corrections adopted from NOTES.md (Sec. 4):

- the bisector of eq. 13 is normalised;
- eq. 15 (x = alpha^lambda) mixes radians and metres and is unbounded: the tangent length is
  ``x = min(s * alpha^lambda, l_in / 2, l_out / 2)`` with ``s`` in metres per radian^lambda, so neighbouring
  fillets never overlap; ``r = x tan(alpha / 2)``, the centre lies ``r / sin(alpha / 2)`` along the bisector,
  and the arc spans ``pi - alpha`` (the fillet of Beard and McLain, "Small Unmanned Aircraft", 2012, ch. 11);
- the arc is drawn in the plane of the two legs from T1 = p - x u_in to T2 = p + x u_out by Rodrigues rotation
  about ``u_in x u_out`` (eqs. 19-21 are 2-D);
- the arc cuts the corner, which pruning never checked: its chords are checked against r_safe and the pitch
  limit, and on failure x is halved (``max_shrinks`` times) before the corner is kept as it is.

A planar fillet between two climbing legs that turn tilts its plane, so its middle chords can climb more steeply
than either leg (measured: 21.7 deg between legs of 15.8 and 20.0 deg). When the planar arc breaks the pitch
limit, a level-turn fillet is tried at the same size: the 2-D fillet of the horizontal projection with the
height interpolated linearly between the tangent points (a helical arc), which spreads the climb evenly.

Here alpha is the interior angle at the corner (pi minus the turn). The arc is split into chords of at most
``arc_step_deg`` of turn, so no vertex of the result turns by more than that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.smooth_kernel import FOUND, PITCH_ONLY, planar_fillets
from planners.world import CollisionChecker, Points3

__all__ = ["SmoothParams", "fillet_points", "helical_fillet_points", "smooth_path"]


@dataclass(frozen=True, kw_only=True)
class SmoothParams:
    """Parameters of tangent-circle smoothing.

    Attributes
    ----------
    lam
        Smoothing exponent lambda of eq. 15 (x grows as alpha^lambda).
    scale_m
        Scale s of the tangent length, metres per radian^lambda.
    arc_step_deg
        Largest turn of one chord of an arc, degrees (capped by the vehicle's ``max_turn_deg`` by the pipeline).
    max_shrinks
        How many times a colliding fillet is halved before the corner is kept.
    """

    lam: float = 1.0
    scale_m: float = 1.0
    arc_step_deg: float = 10.0
    max_shrinks: int = 4

    def __post_init__(self) -> None:
        for name in ("lam", "scale_m", "arc_step_deg"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        if self.arc_step_deg > 90.0:
            raise ValueError(f"arc_step_deg: must be <= 90, got {self.arc_step_deg!r}")
        if isinstance(self.max_shrinks, bool) or not isinstance(self.max_shrinks, int) or self.max_shrinks < 0:
            raise ValueError(f"max_shrinks: must be an integer >= 0, got {self.max_shrinks!r}")


def _cross(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Cross product of two 3-vectors (numpy's ``cross`` costs microseconds of argument handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _rotate(vector: npt.NDArray[np.float64], axis: npt.NDArray[np.float64], angles: npt.NDArray[np.float64]) -> Points3:
    """Rodrigues rotation of one vector (shape (3,)) about a unit axis by each angle."""
    cos = np.cos(angles)[:, None]
    sin = np.sin(angles)[:, None]
    along = axis * float(axis @ vector)
    return np.asarray(vector * cos + _cross(axis, vector) * sin + along * (1.0 - cos))


def fillet_points(
    p_prev: Points3, corner: Points3, p_next: Points3, tangent_m: float, arc_step_deg: float
) -> Points3 | None:
    """Points T1, arc interior, T2 of the fillet with tangent length ``tangent_m`` (``None`` if collinear)."""
    leg_in = corner - p_prev
    leg_out = p_next - corner
    u_in = leg_in / math.sqrt(float(leg_in @ leg_in))
    u_out = leg_out / math.sqrt(float(leg_out @ leg_out))
    normal = _cross(u_in, u_out)
    sin_turn = math.sqrt(float(normal @ normal))
    turn = math.atan2(sin_turn, float(u_in @ u_out))
    if sin_turn < 1e-9 or turn < 1e-9:
        return None
    alpha = math.pi - turn
    radius = tangent_m * math.tan(alpha / 2.0)
    bisector = u_out - u_in
    bisector /= math.sqrt(float(bisector @ bisector))
    centre = corner + bisector * (radius / math.sin(alpha / 2.0))
    t1 = corner - tangent_m * u_in
    chords = max(1, math.ceil(turn / math.radians(arc_step_deg) - 1e-9))
    angles = np.linspace(0.0, turn, chords + 1)
    arc = centre + _rotate(t1 - centre, normal / sin_turn, angles)
    arc[-1] = corner + tangent_m * u_out
    return arc


def helical_fillet_points(
    p_prev: Points3, corner: Points3, p_next: Points3, tangent_m: float, arc_step_deg: float
) -> Points3 | None:
    """The level-turn fillet: a horizontal circular arc with linearly interpolated height (``None`` when the
    horizontal projection does not turn). ``tangent_m`` is the horizontal tangent length."""
    leg_in = corner - p_prev
    leg_out = p_next - corner
    l_in = math.hypot(float(leg_in[0]), float(leg_in[1]))
    l_out = math.hypot(float(leg_out[0]), float(leg_out[1]))
    if l_in < 1e-9 or l_out < 1e-9:
        return None
    tangent_m = min(tangent_m, l_in / 2.0, l_out / 2.0)  # horizontal halves, so neighbouring fillets never overlap
    h_in = leg_in[:2] / l_in
    h_out = leg_out[:2] / l_out
    turn = math.atan2(float(h_in[0] * h_out[1] - h_in[1] * h_out[0]), float(h_in @ h_out))
    sweep = abs(turn)
    if sweep < 1e-9 or sweep > math.pi - 1e-6:
        return None
    t1 = corner - leg_in * (tangent_m / l_in)
    t2 = corner + leg_out * (tangent_m / l_out)
    radius = tangent_m * math.tan((math.pi - sweep) / 2.0)
    side = 1.0 if turn > 0 else -1.0
    centre = t1[:2] + radius * side * np.array([-h_in[1], h_in[0]])
    chords = max(1, math.ceil(sweep / math.radians(arc_step_deg) - 1e-9))
    angles = np.linspace(0.0, sweep, chords + 1) * side
    rel = t1[:2] - centre
    cos, sin = np.cos(angles), np.sin(angles)
    arc = np.empty((chords + 1, 3))
    arc[:, 0] = centre[0] + cos * rel[0] - sin * rel[1]
    arc[:, 1] = centre[1] + sin * rel[0] + cos * rel[1]
    arc[:, 2] = np.linspace(float(t1[2]), float(t2[2]), chords + 1)
    arc[-1] = t2
    return arc


def _tangent_length(p_prev: Points3, corner: Points3, p_next: Points3, params: SmoothParams) -> float:
    leg_in = corner - p_prev
    leg_out = p_next - corner
    l_in = math.sqrt(float(leg_in @ leg_in))
    l_out = math.sqrt(float(leg_out @ leg_out))
    if l_in <= 0.0 or l_out <= 0.0:
        return 0.0
    cos = float(leg_in @ leg_out) / (l_in * l_out)
    alpha = math.pi - math.acos(min(max(cos, -1.0), 1.0))
    return min(float(params.scale_m * alpha**params.lam), l_in / 2, l_out / 2)


def _capped_climb(arc: Points3, tan_pitch: float) -> Points3:
    """The level-turn arc with its climb capped at the pitch limit: the height it cannot gain in the turn is
    left to the straight after it (checked with the whole path)."""
    out = arc.copy()
    run = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(arc[:, 0]), np.diff(arc[:, 1])))])
    rise = arc[:, 2] - arc[0, 2]
    limit = tan_pitch * run * (1.0 - 1e-9)
    out[:, 2] = arc[0, 2] + np.clip(rise, -limit, limit)
    return out


def _first_ok(arcs: list[Points3], checker: CollisionChecker) -> tuple[int, bool]:
    """Index of the first flyable arc (-1 if none) and whether some arc failed on pitch alone; the chords of all
    arcs go to the collision kernel in one call."""
    chords_a = np.vstack([arc[:-1] for arc in arcs])
    chords_b = np.vstack([arc[1:] for arc in arcs])
    tan_pitch = checker.world.tan_pitch
    steep = np.zeros(len(chords_a), dtype=bool)
    if math.isfinite(tan_pitch):
        dz = np.abs(chords_b[:, 2] - chords_a[:, 2])
        steep = dz > tan_pitch * np.hypot(chords_b[:, 0] - chords_a[:, 0], chords_b[:, 1] - chords_a[:, 1]) + 1e-9
    free = checker.segments_free(chords_a, chords_b)
    bounds = np.cumsum([0] + [len(arc) - 1 for arc in arcs])
    pitch_only = False
    for i in range(len(arcs)):
        lo, hi = bounds[i], bounds[i + 1]
        if free[lo:hi].all():
            if not steep[lo:hi].any():
                return i, pitch_only
            pitch_only = True
    return -1, pitch_only


def _fillet(
    p_prev: Points3, corner: Points3, p_next: Points3, checker: CollisionChecker, params: SmoothParams
) -> Points3:
    """The largest flyable fillet among: planar, then (only where a planar one failed on pitch alone) level-turn,
    then level-turn with capped climb; each at the tangent length halved up to ``max_shrinks`` times. The corner
    itself when none fits. (``smooth_path`` runs the planar step in ``smooth_kernel.planar_fillets``; this is
    the reference it is tested against.)"""
    tangent = _tangent_length(p_prev, corner, p_next, params)
    sizes = [tangent / 2.0**k for k in range(params.max_shrinks + 1)]
    planar = [fillet_points(p_prev, corner, p_next, x, params.arc_step_deg) for x in sizes]
    arcs = [a for a in planar if a is not None]
    if not arcs:
        return np.asarray(corner[None, :])
    best, pitch_only = _first_ok(arcs, checker)
    if best >= 0:
        return arcs[best]
    if not pitch_only:
        return np.asarray(corner[None, :])
    return _level_fillet(p_prev, corner, p_next, checker, params, sizes)


def _level_fillet(
    p_prev: Points3,
    corner: Points3,
    p_next: Points3,
    checker: CollisionChecker,
    params: SmoothParams,
    sizes: list[float],
) -> Points3:
    """The level-turn fillet, then the one with capped climb, of the first flyable size; the corner if none."""
    level = [
        a
        for a in (helical_fillet_points(p_prev, corner, p_next, x, params.arc_step_deg) for x in sizes)
        if a is not None
    ]
    tan_pitch = checker.world.tan_pitch
    for candidates in (level, [_capped_climb(a, tan_pitch) for a in level] if math.isfinite(tan_pitch) else []):
        if candidates:
            best, _ = _first_ok(candidates, checker)
            if best >= 0:
                return candidates[best]
    return np.asarray(corner[None, :])


def _pieces(path: Points3, checker: CollisionChecker, params: SmoothParams) -> list[Points3]:
    """Each interior corner's fillet (``_fillet``): the planar ones of all corners in one kernel call, the
    level-turn ones in Python where a corner needs them."""
    w = checker.world
    status, bounds, points = planar_fillets(
        path,
        float(params.scale_m),
        float(params.lam),
        float(params.arc_step_deg),
        np.int64(params.max_shrinks),
        w.r_safe_m,
        w.tan_pitch,
        w.origin_m,
        w.resolution_m,
        checker.geo(),
    )
    pieces = []
    for c in range(1, len(path) - 1):
        kind = int(status[c - 1])
        if kind == FOUND:
            pieces.append(points[bounds[c - 1] : bounds[c]])
        elif kind == PITCH_ONLY:
            tangent = _tangent_length(path[c - 1], path[c], path[c + 1], params)
            sizes = [tangent / 2.0**k for k in range(params.max_shrinks + 1)]
            pieces.append(_level_fillet(path[c - 1], path[c], path[c + 1], checker, params, sizes))
        else:
            pieces.append(path[c][None, :])
    return pieces


def _assemble(path: Points3, pieces: list[Points3]) -> tuple[Points3, npt.NDArray[np.int64]]:
    """The smoothed polyline and, for each of its points, the index of the corner piece it belongs to (-1 for
    the end points)."""
    points = [path[:1], *pieces, path[-1:]]
    owner = [np.array([-1])] + [np.full(len(p), i) for i, p in enumerate(pieces)] + [np.array([-1])]
    out = np.vstack(points)
    own = np.concatenate(owner)
    step = np.linalg.norm(np.diff(out, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-9])
    keep[-1] = True
    out, own = out[keep], own[keep]
    out[0], out[-1] = path[0], path[-1]
    return np.asarray(out), np.asarray(own)


_SAME_POINT_M = 1e-9  # points closer than this on every axis are one point


def _distinct(path: Points3) -> Points3:
    """The polyline without repeated points (a corner needs two legs of some length); both ends kept exactly."""
    if len(path) <= 2:
        return path
    step = np.abs(np.diff(path, axis=0)).max(axis=1)
    keep = np.concatenate([[True], step > _SAME_POINT_M])
    if not keep[-1]:  # the goal repeats the point kept before it: keep the goal instead (not the start)
        before = int(np.nonzero(keep[:-1])[0][-1])
        keep[before], keep[-1] = before == 0, True
    distinct: Points3 = path[keep]
    return distinct


def smooth_path(path_enu_m: Points3, checker: CollisionChecker, params: SmoothParams) -> Points3:
    """Replace each corner of the polyline by a checked circular fillet; end points are kept exactly.

    The assembled path is checked segment by segment (the straights between fillets included: a capped climb
    moves the end of its arc off the leg); a fillet next to a failing segment is put back to its corner until
    every segment is flyable. With every fillet put back this is the input path, so the loop ends.
    """
    path = _distinct(np.asarray(path_enu_m, dtype=np.float64))
    if len(path) <= 2:
        return path.copy()
    pieces = _pieces(path, checker, params)
    for _ in range(len(pieces) + 1):
        out, owner = _assemble(path, pieces)
        a, b = out[:-1], out[1:]
        dz = np.abs(b[:, 2] - a[:, 2])
        horizontal = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
        bad = ~checker.segments_free(a, b)
        if math.isfinite(checker.world.tan_pitch):
            bad |= dz > checker.world.tan_pitch * horizontal + 1e-9
        if not np.any(bad):
            return out
        culprits = {int(o) for s in np.nonzero(bad)[0] for o in (owner[s], owner[s + 1]) if o >= 0}
        for c in culprits:
            pieces[c] = path[c + 1][None, :]
    return _assemble(path, pieces)[0]
