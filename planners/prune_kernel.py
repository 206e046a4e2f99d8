"""numba kernels of inflection-point correction: the visibility test and the two pruning rules."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.nrt_free import njit_no_refcount
from planners.world_kernels import segment_free

__all__ = ["dp_prune_kernel", "greedy_prune_kernel", "visible"]

_EPS = 1e-9


@njit_no_refcount
def visible(a, b, r, tan_pitch, origin, res, geo):
    """The straight segment is flyable: climb angle within the limit and the capsule free (exact)."""
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    dz = abs(b[2] - a[2])
    if dz > tan_pitch * math.hypot(b[0] - a[0], b[1] - a[1]) + _EPS:
        return False
    return segment_free(a, b, r, origin, res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch)


@njit(cache=True, nogil=True)
def greedy_prune_kernel(points, r, tan_pitch, origin, res, geo):
    """Indices kept by the paper's rule (Sec. 3): extend from the current point while the segment is
    flyable; on the first failure the previous point becomes the current one and is kept."""
    n = points.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    count = 1
    current = 0
    i = 1
    while i < n:
        if i == current + 1 or visible(points[current], points[i], r, tan_pitch, origin, res, geo):
            i += 1
        else:
            current = i - 1
            keep[count] = current
            count += 1
    keep[count] = n - 1
    return keep[: count + 1]


@njit(cache=True, nogil=True)
def dp_prune_kernel(points, r, tan_pitch, origin, res, geo, length_slack, max_segments):
    """Indices of the flyable sub-polyline with the fewest segments among those at most ``1 + length_slack``
    times as long as the shortest one, shortest among equals (``length_slack = inf``: fewest, then shortest),
    but never more than ``max_segments`` segments when a path of that many exists (the greedy rule's count, so
    the DP never leaves more turning points than the paper's rule on the same path).

    A dynamic programme over the vertex-visibility graph in path order (NOTES.md, Sec. 3): ``best[k, j]`` is
    the shortest length reaching vertex j with exactly k segments. Consecutive vertices are always visible
    (they are the input path's own segments), so every vertex is reachable. A pair is tested for visibility
    only when it would improve some ``best[k, j]``.
    """
    n = points.shape[0]
    best = np.empty((n, n))
    prev = np.empty((n, n), dtype=np.int64)
    for a in range(n):  # loops, not np.full: see search_kernels.pad_clearance
        for b in range(n):
            best[a, b] = math.inf
            prev[a, b] = -1
    best[0, 0] = 0.0
    for j in range(1, n):
        for i in range(j - 1, -1, -1):
            d = math.sqrt(
                (points[j, 0] - points[i, 0]) ** 2
                + (points[j, 1] - points[i, 1]) ** 2
                + (points[j, 2] - points[i, 2]) ** 2
            )
            useful = False
            for k in range(1, j + 1):
                if best[k - 1, i] + d < best[k, j]:
                    useful = True
                    break
            if not useful or (i < j - 1 and not visible(points[i], points[j], r, tan_pitch, origin, res, geo)):
                continue
            for k in range(1, j + 1):
                cand = best[k - 1, i] + d
                if cand < best[k, j]:
                    best[k, j] = cand
                    prev[k, j] = i
    shortest = math.inf
    for k in range(n):  # a loop, not np.min: that compiles a reduction for half a second
        shortest = min(shortest, best[k, n - 1])
    k = 1
    while not (
        best[k, n - 1] < math.inf and (best[k, n - 1] <= shortest * (1.0 + length_slack) + 1e-9 or k >= max_segments)
    ):
        k += 1
    out = np.empty(k + 1, dtype=np.int64)
    v = n - 1
    for q in range(k, -1, -1):
        out[q] = v
        v = prev[q, v]
    return out


@njit_no_refcount
def _try_move(points, i, tx, ty, tz, r, tan_pitch, origin, res, geo, iterations, check_prev, check_next, u):
    """Move vertex i towards the target ``(tx, ty, tz)`` by the largest bisected fraction that keeps the checked
    segments to its neighbours flyable; return the distance moved. ``u`` is scratch of 3 floats. (Scalar code:
    the array expressions it replaces compiled numba's broadcasting and its error messages, 3 s on a fresh
    checkout.)"""
    v0, v1, v2 = points[i, 0], points[i, 1], points[i, 2]
    lo = 0.0
    hi = 1.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        u[0] = v0 + mid * (tx - v0)
        u[1] = v1 + mid * (ty - v1)
        u[2] = v2 + mid * (tz - v2)
        ok = True
        if check_prev:
            ok = visible(points[i - 1], u, r, tan_pitch, origin, res, geo)
        if ok and check_next:
            ok = visible(u, points[i + 1], r, tan_pitch, origin, res, geo)
        if ok:
            lo = mid
        else:
            hi = mid
    if lo == 0.0:
        return 0.0
    d0, d1, d2 = tx - v0, ty - v1, tz - v2
    points[i, 0] = v0 + lo * d0
    points[i, 1] = v1 + lo * d1
    points[i, 2] = v2 + lo * d2
    return lo * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit_no_refcount
def _chord_point(points, i):
    """The point of the chord between vertices ``i - 1`` and ``i + 1`` closest to vertex ``i``."""
    a0, a1, a2 = points[i - 1, 0], points[i - 1, 1], points[i - 1, 2]
    d0, d1, d2 = points[i + 1, 0] - a0, points[i + 1, 1] - a1, points[i + 1, 2] - a2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    t = 0.0
    if dd != 0.0:
        along = (points[i, 0] - a0) * d0 + (points[i, 1] - a1) * d1 + (points[i, 2] - a2) * d2
        t = min(max(along / dd, 0.0), 1.0)
    return a0 + t * d0, a1 + t * d1, a2 + t * d2


@njit(cache=True, nogil=True)
def slide_kernel(points, r, tan_pitch, origin, res, geo, passes, iterations):
    """Shorten a flyable polyline in place by moving interior vertices (keeps the count and the end points).

    Each sweep moves every vertex (1) towards the nearest point of the chord between its neighbours and then
    (2, 3) along each of its legs, each time by the largest bisected fraction that keeps both adjacent segments
    flyable. Every move is towards a point where the two segments are no longer than before (the sum of the
    distances to the neighbours is convex), so the path never gets longer. Sweeps stop when nothing moves
    more than 1 mm.
    """
    n = points.shape[0]
    yes, no = n > 0, n < 0
    u = np.empty(3)
    for _ in range(passes):
        moved = 0.0
        for i in range(1, n - 1):
            tx, ty, tz = _chord_point(points, i)
            # the flags are variables, not literals: literal flags compile _try_move once per combination
            moved += _try_move(points, i, tx, ty, tz, r, tan_pitch, origin, res, geo, iterations, yes, yes, u)
            tx, ty, tz = points[i - 1, 0], points[i - 1, 1], points[i - 1, 2]
            moved += _try_move(points, i, tx, ty, tz, r, tan_pitch, origin, res, geo, iterations, no, yes, u)
            tx, ty, tz = points[i + 1, 0], points[i + 1, 1], points[i + 1, 2]
            moved += _try_move(points, i, tx, ty, tz, r, tan_pitch, origin, res, geo, iterations, yes, no, u)
        if moved < 1e-3:
            break
    return points
