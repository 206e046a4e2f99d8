"""Exact distances from points and segments to the true obstacle shapes (numba kernels).

Obstacles are packed into flat arrays so the kernels stay free of Python objects (kernels take the array and a
row index ``o``: a row view costs more than the distance in numba):

- ``kinds[i]``: ``BOX``, ``CYLINDER`` or ``SPHERE``;
- ``params[i, :]``: box ``(xmin, ymin, zmin, xmax, ymax, zmax)``, cylinder ``(cx, cy, radius, zmin, zmax, -)``,
  sphere ``(cx, cy, cz, radius, -, -)``, all ENU metres;
- ``aabbs[i, :]``: the axis-aligned bounding box ``(xmin, ymin, zmin, xmax, ymax, zmax)``.

Distances are Euclidean, from the query to the closed solid (zero inside). Segment-box and segment-sphere
distances are closed-form (the squared distance to a box along a segment is piecewise quadratic between the
points where a coordinate crosses a face plane). Segment-cylinder distance minimises the distance to a convex
set along the segment, a convex function of the segment parameter, by golden-section search to 1e-12 of the
parameter: exact to rounding, and never a sampling of points.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from planners.nrt_free import njit_no_refcount
from planners.scenario import Box, Cylinder, Obstacle

__all__ = [
    "BOX",
    "CYLINDER",
    "SPHERE",
    "pack_obstacles",
    "point_distance",
    "segment_distance",
]

BOX = 0
CYLINDER = 1
SPHERE = 2

_GOLDEN = 0.6180339887498949


def pack_obstacles(
    obstacles: tuple[Obstacle, ...],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Pack scenario obstacles into ``(kinds, params, aabbs)`` arrays for the kernels.

    One flat list of numbers per obstacle, then whole-array arithmetic per kind (a Python loop building rows
    took 0.8 ms for the paper maps' 500 boxes).
    """
    n = len(obstacles)
    kinds = np.empty(n, dtype=np.int64)
    rows: list[float] = []
    for q, o in enumerate(obstacles):
        if isinstance(o, Box):
            kinds[q] = BOX
            rows.extend(o.min_enu_m)
            rows.extend(o.max_enu_m)
        elif isinstance(o, Cylinder):
            kinds[q] = CYLINDER
            rows.extend((*o.center_en_m, o.radius_m, o.z_min_m, o.z_max_m, 0.0))
        else:
            kinds[q] = SPHERE
            rows.extend((*o.center_enu_m, o.radius_m, 0.0, 0.0))
    params = np.array(rows, dtype=np.float64).reshape(n, 6)
    aabbs = params.copy()
    cyl = kinds == CYLINDER
    c = params[cyl]
    aabbs[cyl] = np.stack(
        [c[:, 0] - c[:, 2], c[:, 1] - c[:, 2], c[:, 3], c[:, 0] + c[:, 2], c[:, 1] + c[:, 2], c[:, 4]], 1
    )
    sph = kinds == SPHERE
    s = params[sph]
    aabbs[sph] = np.concatenate([s[:, :3] - s[:, 3:4], s[:, :3] + s[:, 3:4]], axis=1)
    return kinds, params, aabbs


@njit(cache=True, nogil=True, inline="always")
def _point_box(px: float, py: float, pz: float, P: npt.NDArray[np.float64], o: int) -> float:
    dx = max(P[o, 0] - px, 0.0, px - P[o, 3])
    dy = max(P[o, 1] - py, 0.0, py - P[o, 4])
    dz = max(P[o, 2] - pz, 0.0, pz - P[o, 5])
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True, inline="always")
def _point_cylinder(px: float, py: float, pz: float, P: npt.NDArray[np.float64], o: int) -> float:
    radial = max(math.hypot(px - P[o, 0], py - P[o, 1]) - P[o, 2], 0.0)
    vertical = max(P[o, 3] - pz, 0.0, pz - P[o, 4])
    return math.hypot(radial, vertical)


@njit(cache=True, nogil=True, inline="always")
def _point_sphere(px: float, py: float, pz: float, P: npt.NDArray[np.float64], o: int) -> float:
    dx, dy, dz = px - P[o, 0], py - P[o, 1], pz - P[o, 2]
    return max(math.sqrt(dx * dx + dy * dy + dz * dz) - float(P[o, 3]), 0.0)


@njit(cache=True, nogil=True, inline="always")
def point_distance(px: float, py: float, pz: float, kind: int, P: npt.NDArray[np.float64], o: int) -> float:
    """Distance (m) from the point to one obstacle's solid (0 inside)."""
    if kind == BOX:
        return _point_box(px, py, pz, P, o)
    if kind == CYLINDER:
        return _point_cylinder(px, py, pz, P, o)
    return _point_sphere(px, py, pz, P, o)


@njit(cache=True, nogil=True, inline="always")
def _axis_term(a: float, d: float, lo: float, hi: float, tm: float) -> tuple[float, float, float]:
    """Coefficients of one axis's squared excess ``qa t^2 + qb t + qc`` on an interval holding ``tm``."""
    x = a + tm * d
    if x < lo:
        off = a - lo
    elif x > hi:
        off = a - hi
    else:
        return 0.0, 0.0, 0.0
    return d * d, 2.0 * d * off, off * off


@njit(cache=True, nogil=True, inline="always")
def _box_sq_on_interval(
    a: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    dz: float,
    P: npt.NDArray[np.float64],
    o: int,
    t0: float,
    t1: float,
) -> float:
    """Minimum over t in [t0, t1] of the squared distance from a + t d to the box.

    On the interval each axis is wholly below, inside or above the box's slab (tested at the midpoint), so the
    squared distance is one quadratic ``qa t^2 + qb t + qc``, minimised in closed form.
    """
    tm = 0.5 * (t0 + t1)
    ax, bx, cx = _axis_term(a[0], dx, P[o, 0], P[o, 3], tm)
    ay, by, cy = _axis_term(a[1], dy, P[o, 1], P[o, 4], tm)
    az, bz, cz = _axis_term(a[2], dz, P[o, 2], P[o, 5], tm)
    qa = ax + ay + az
    qb = bx + by + bz
    qc = cx + cy + cz
    if qa > 0.0:
        t = min(max(-qb / (2.0 * qa), t0), t1)
    elif qb > 0.0:
        t = t0
    else:
        t = t1
    return max(qa * t * t + qb * t + qc, 0.0)


@njit(cache=True, nogil=True, inline="always")
def _insert(cuts: npt.NDArray[np.float64], n: int, t: float) -> int:
    """Insert ``t`` into the sorted prefix ``cuts[:n]`` when it lies strictly inside (0, 1)."""
    if not 0.0 < t < 1.0:
        return n
    i = n
    while i > 0 and cuts[i - 1] > t:
        cuts[i] = cuts[i - 1]
        i -= 1
    cuts[i] = t
    return n + 1


@njit(cache=True, nogil=True, inline="always")
def _segment_box(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    P: npt.NDArray[np.float64],
    o: int,
    cuts: npt.NDArray[np.float64],
) -> float:
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    cuts[0] = 0.0
    n = 1
    for k in range(3):  # loops with one call site each: every inlined copy costs compile time on a fresh checkout
        d = b[k] - a[k]
        if d != 0.0:
            for face in range(k, k + 4, 3):
                n = _insert(cuts, n, (P[o, face] - a[k]) / d)
    cuts[n] = 1.0
    n += 1
    best = math.inf
    for i in range(n - 1):
        if i == 0 or cuts[i + 1] > cuts[i]:
            best = min(best, _box_sq_on_interval(a, dx, dy, dz, P, o, cuts[i], cuts[i + 1]))
    return math.sqrt(best)


@njit(cache=True, nogil=True, inline="always")
def _segment_sphere(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], P: npt.NDArray[np.float64], o: int
) -> float:
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    dd = dx * dx + dy * dy + dz * dz
    t = 0.0
    if dd > 0.0:
        t = ((P[o, 0] - a[0]) * dx + (P[o, 1] - a[1]) * dy + (P[o, 2] - a[2]) * dz) / dd
        t = min(max(t, 0.0), 1.0)
    return _point_sphere(a[0] + t * dx, a[1] + t * dy, a[2] + t * dz, P, o)


@njit(cache=True, nogil=True, inline="always")
def _segment_cylinder(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], P: npt.NDArray[np.float64], o: int
) -> float:
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    lo = 0.0
    hi = 1.0
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = _point_cylinder(a[0] + x1 * d0, a[1] + x1 * d1, a[2] + x1 * d2, P, o)
    f2 = _point_cylinder(a[0] + x2 * d0, a[1] + x2 * d1, a[2] + x2 * d2, P, o)
    while hi - lo > 1e-12:
        if f1 <= f2:
            hi = x2
            x2 = x1
            f2 = f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = _point_cylinder(a[0] + x1 * d0, a[1] + x1 * d1, a[2] + x1 * d2, P, o)
        else:
            lo = x1
            x1 = x2
            f1 = f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = _point_cylinder(a[0] + x2 * d0, a[1] + x2 * d1, a[2] + x2 * d2, P, o)
        if f1 == 0.0 or f2 == 0.0:
            return 0.0
    ends = min(_point_cylinder(a[0], a[1], a[2], P, o), _point_cylinder(b[0], b[1], b[2], P, o))
    return min(f1, f2, ends)


@njit_no_refcount
def segment_distance(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    kind: int,
    P: npt.NDArray[np.float64],
    o: int,
    scratch: npt.NDArray[np.float64],
) -> float:
    """Exact distance (m) from the closed segment ``a``-``b`` to one obstacle's solid (0 if they touch).

    ``scratch`` is a work array of at least 8 floats (kept by the caller, so the kernel allocates nothing).
    """
    if kind == BOX:
        return _segment_box(a, b, P, o, scratch)
    if kind == CYLINDER:
        return _segment_cylinder(a, b, P, o)
    return _segment_sphere(a, b, P, o)


@njit(cache=True, nogil=True, inline="always")
def segment_aabb_gap(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], boxes: npt.NDArray[np.float64], o: int
) -> float:
    """A lower bound on the distance from the segment to obstacle ``o``: the gap between their bounding boxes
    (``boxes[o]``; rows are indexed here, not sliced, since a row view costs more than the test in numba)."""
    gap2 = 0.0
    for k in range(3):
        lo = min(a[k], b[k])
        hi = max(a[k], b[k])
        g = max(boxes[o, k] - hi, 0.0, lo - boxes[o, k + 3])
        gap2 += g * g
    return math.sqrt(gap2)
