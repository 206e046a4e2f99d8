# mypy: disallow-untyped-defs=False, disallow-untyped-calls=False, disallow-incomplete-defs=False
"""numba kernel of tangent-circle smoothing: the planar fillet of every corner, checked (``tangent_smoothing``).

The Python version built five small arrays per fillet size and called the collision kernel once per corner:
1.3-2 ms of a plan on the paper maps. This kernel computes the same fillets (``tangent_smoothing.fillet_points``,
written out with the same operations) and checks their chords (capsule and pitch) in one call for all corners.
The level-turn fillets, which only corners whose planar fillets all fail on pitch need, stay in Python.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.nrt_free import njit_no_refcount
from planners.world_kernels import segment_free

__all__ = ["FOUND", "KEEP_CORNER", "PITCH_ONLY", "planar_fillets"]

FOUND = 0
"""A planar fillet is flyable: its points are the corner's piece."""
PITCH_ONLY = 1
"""No planar fillet is flyable, and one of them failed on pitch alone: try the level-turn fillets."""
KEEP_CORNER = 2
"""No fillet (collinear legs, or every planar one collides): the corner stays."""


@njit(cache=True, nogil=True, inline="always")
def _dot(a0, a1, a2, b0, b1, b2):
    return a0 * b0 + a1 * b1 + a2 * b2


@njit_no_refcount
def _tangent_length(path, c, scale_m, lam):
    """``tangent_smoothing._tangent_length`` of corner ``c``."""
    in0, in1, in2 = path[c, 0] - path[c - 1, 0], path[c, 1] - path[c - 1, 1], path[c, 2] - path[c - 1, 2]
    out0, out1, out2 = path[c + 1, 0] - path[c, 0], path[c + 1, 1] - path[c, 1], path[c + 1, 2] - path[c, 2]
    l_in = math.sqrt(_dot(in0, in1, in2, in0, in1, in2))
    l_out = math.sqrt(_dot(out0, out1, out2, out0, out1, out2))
    cos = _dot(in0, in1, in2, out0, out1, out2) / (l_in * l_out)
    alpha = math.pi - math.acos(min(max(cos, -1.0), 1.0))
    return min(scale_m * alpha**lam, l_in / 2, l_out / 2)


@njit_no_refcount
def _fillet(path, c, tangent_m, arc_step_deg, out):
    """``tangent_smoothing.fillet_points`` of corner ``c`` into ``out`` (rows ``0..chords``); the number of points,
    0 when the legs are collinear."""
    p_prev, corner, p_next = path[c - 1], path[c], path[c + 1]
    in0, in1, in2 = corner[0] - p_prev[0], corner[1] - p_prev[1], corner[2] - p_prev[2]
    out0, out1, out2 = p_next[0] - corner[0], p_next[1] - corner[1], p_next[2] - corner[2]
    n_in = math.sqrt(_dot(in0, in1, in2, in0, in1, in2))
    n_out = math.sqrt(_dot(out0, out1, out2, out0, out1, out2))
    ui0, ui1, ui2 = in0 / n_in, in1 / n_in, in2 / n_in
    uo0, uo1, uo2 = out0 / n_out, out1 / n_out, out2 / n_out
    nx = ui1 * uo2 - ui2 * uo1
    ny = ui2 * uo0 - ui0 * uo2
    nz = ui0 * uo1 - ui1 * uo0
    sin_turn = math.sqrt(_dot(nx, ny, nz, nx, ny, nz))
    turn = math.atan2(sin_turn, _dot(ui0, ui1, ui2, uo0, uo1, uo2))
    if sin_turn < 1e-9 or turn < 1e-9:
        return 0
    alpha = math.pi - turn
    radius = tangent_m * math.tan(alpha / 2.0)
    b0, b1, b2 = uo0 - ui0, uo1 - ui1, uo2 - ui2
    nb = math.sqrt(_dot(b0, b1, b2, b0, b1, b2))
    b0, b1, b2 = b0 / nb, b1 / nb, b2 / nb
    reach = radius / math.sin(alpha / 2.0)
    c0, c1, c2 = corner[0] + b0 * reach, corner[1] + b1 * reach, corner[2] + b2 * reach
    v0 = corner[0] - tangent_m * ui0 - c0
    v1 = corner[1] - tangent_m * ui1 - c1
    v2 = corner[2] - tangent_m * ui2 - c2
    chords = max(1, math.ceil(turn / math.radians(arc_step_deg) - 1e-9))
    a0, a1, a2 = nx / sin_turn, ny / sin_turn, nz / sin_turn
    along = _dot(a0, a1, a2, v0, v1, v2)
    x0, x1, x2 = a1 * v2 - a2 * v1, a2 * v0 - a0 * v2, a0 * v1 - a1 * v0  # axis x vector
    step = turn / chords
    for q in range(chords + 1):
        angle = turn if q == chords else q * step
        cs, sn = math.cos(angle), math.sin(angle)
        out[q, 0] = c0 + (v0 * cs + x0 * sn + a0 * along * (1.0 - cs))
        out[q, 1] = c1 + (v1 * cs + x1 * sn + a1 * along * (1.0 - cs))
        out[q, 2] = c2 + (v2 * cs + x2 * sn + a2 * along * (1.0 - cs))
    out[chords, 0] = corner[0] + tangent_m * uo0
    out[chords, 1] = corner[1] + tangent_m * uo1
    out[chords, 2] = corner[2] + tangent_m * uo2
    return chords + 1


@njit(cache=True, nogil=True)
def planar_fillets(path, scale_m, lam, arc_step_deg, max_shrinks, r, tan_pitch, origin, res, geo):
    """For each interior corner ``c = 1 .. n - 2``, the first flyable planar fillet (chords free of obstacles and
    within the pitch limit) among the tangent lengths ``x, x / 2, ..., x / 2**max_shrinks``
    (``tangent_smoothing._fillet``'s planar step).

    Returns ``(status, bounds, points)``: ``status[c - 1]`` is ``FOUND``, ``PITCH_ONLY`` or ``KEEP_CORNER``, and a
    found fillet's points are ``points[bounds[c - 1]:bounds[c]]``.
    """
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    n = path.shape[0]
    corners = max(n - 2, 0)
    status = np.empty(corners, dtype=np.int64)
    bounds = np.empty(corners + 1, dtype=np.int64)
    for c in range(corners):  # loops, not np.full and np.zeros: see search_kernels.pad_clearance
        status[c] = KEEP_CORNER
    for c in range(corners + 1):
        bounds[c] = 0
    most = math.ceil(180.0 / arc_step_deg) + 2
    points = np.empty((corners * most, 3))
    arc = np.empty((most, 3))
    check_pitch = math.isfinite(tan_pitch)
    used = 0
    for c in range(1, n - 1):
        tangent = _tangent_length(path, c, scale_m, lam)
        pitch_only = False
        found = -1
        for k in range(max_shrinks + 1):
            count = _fillet(path, c, tangent / 2.0**k, arc_step_deg, arc)
            if count == 0:
                continue
            free = True
            steep = False
            for q in range(count - 1):
                a, b = arc[q], arc[q + 1]
                if check_pitch:
                    dz = abs(b[2] - a[2])
                    if dz > tan_pitch * math.hypot(b[0] - a[0], b[1] - a[1]) + 1e-9:
                        steep = True
                if not segment_free(a, b, r, origin, res, cells, cell_start, cell_items, kinds, params, aabbs, stamps,
                                    scratch):  # fmt: skip
                    free = False
                    break
            if free:
                if not steep:
                    found = count
                    break
                pitch_only = True
        if found > 0:
            status[c - 1] = FOUND
            for q in range(found):
                points[used + q, 0] = arc[q, 0]
                points[used + q, 1] = arc[q, 1]
                points[used + q, 2] = arc[q, 2]
            used += found
        elif pitch_only:
            status[c - 1] = PITCH_ONLY
        bounds[c] = used
    return status, bounds, points[:used].copy()
