"""numba kernels of the world model: clearance field, broad phase, exact segment tests.

The broad phase is a uniform grid of cells of the planning resolution. Each obstacle is listed (CSR arrays) in
every cell that its bounding box, grown by the clearance, touches. A segment query walks the cells the segment
crosses with the Amanatides-Woo traversal ("A fast voxel traversal algorithm for ray tracing", Eurographics 1987)
and computes the exact distance to each listed obstacle once (a stamp array removes repeats). Any point of the
segment within ``r`` of an obstacle lies in that obstacle's grown box, so in a listed cell the walk visits: the
test is exact, not a sampling.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from planners.geometry import BOX, point_distance, segment_aabb_gap, segment_distance
from planners.nrt_free import njit_no_refcount

__all__ = [
    "build_broadphase",
    "clearance_field",
    "min_segment_clearance",
    "segment_free",
    "segments_free",
]

_EPS = 1e-9
_LOCAL_ORDER_CELLS = 1 << 20
"""Broad phases of more cells than this (8 MB of list starts) are filled in an order of locality
(``build_broadphase``)."""


@njit(cache=True, nogil=True)
def clearance_field(
    origin: npt.NDArray[np.float64],
    res: float,
    shape: npt.NDArray[np.int64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
    cap_m: float,
) -> npt.NDArray[np.float64]:
    """Exact distance from every grid node to the nearest obstacle, capped at ``cap_m`` (flat, C order).

    Boxes go first, as squared distances with the per-axis excesses hoisted out of the inner loop (the same
    expressions as ``geometry._point_box``; the square root of the smallest square is the smallest distance),
    then the other shapes by ``point_distance``.
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    out = np.empty(nx * ny * nz)
    for q in range(out.shape[0]):  # a loop, not np.full: see search_kernels.pad_clearance
        out[q] = math.inf
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    dz2 = np.empty(nz)
    for o in range(kinds.shape[0]):
        if kinds[o] != BOX:
            continue
        _node_range(o, origin, res, shape, aabbs, cap_m, lo, hi)
        for kk in range(lo[2], hi[2] + 1):
            z = origin[2] + kk * res
            dz = max(params[o, 2] - z, 0.0, z - params[o, 5])
            dz2[kk] = dz * dz
        for i in range(lo[0], hi[0] + 1):
            x = origin[0] + i * res
            dx = max(params[o, 0] - x, 0.0, x - params[o, 3])
            for j in range(lo[1], hi[1] + 1):
                y = origin[1] + j * res
                dy = max(params[o, 1] - y, 0.0, y - params[o, 4])
                dxy = dx * dx + dy * dy
                base = (i * ny + j) * nz
                for kk in range(lo[2], hi[2] + 1):
                    d2 = dxy + dz2[kk]
                    if d2 < out[base + kk]:
                        out[base + kk] = d2
    for q in range(out.shape[0]):
        out[q] = min(math.sqrt(out[q]), cap_m)
    for o in range(kinds.shape[0]):
        if kinds[o] == BOX:
            continue
        _node_range(o, origin, res, shape, aabbs, cap_m, lo, hi)
        for i in range(lo[0], hi[0] + 1):
            x = origin[0] + i * res
            for j in range(lo[1], hi[1] + 1):
                y = origin[1] + j * res
                base = (i * ny + j) * nz
                for kk in range(lo[2], hi[2] + 1):
                    d = point_distance(x, y, origin[2] + kk * res, kinds[o], params, o)
                    if d < out[base + kk]:
                        out[base + kk] = d
    return out


@njit(cache=True, nogil=True, inline="always")
def _node_range(
    o: int,
    origin: npt.NDArray[np.float64],
    res: float,
    shape: npt.NDArray[np.int64],
    aabbs: npt.NDArray[np.float64],
    cap_m: float,
    lo: npt.NDArray[np.int64],
    hi: npt.NDArray[np.int64],
) -> None:
    """The index box ``[lo, hi]`` of the nodes within ``cap_m`` of obstacle ``o``'s bounding box."""
    for k in range(3):
        lo[k] = max(math.ceil((aabbs[o, k] - cap_m - origin[k]) / res - _EPS), 0)
        hi[k] = min(math.floor((aabbs[o, k + 3] + cap_m - origin[k]) / res + _EPS), shape[k] - 1)


@njit(cache=True, nogil=True)
def build_broadphase(
    origin: npt.NDArray[np.float64],
    res: float,
    cells: npt.NDArray[np.int64],
    aabbs: npt.NDArray[np.float64],
    grow_m: float,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int32]]:
    """CSR lists ``(cell_start, cell_items)`` of the obstacles whose grown box touches each cell, each list in
    ascending obstacle order.

    Counts, prefix sums and fill cursors share one array (each cell's cursor runs from its start to the next
    cell's, then the array shifts back by one): on a 200 x 200 x 50 lattice the separate arrays cost 16 MB of
    fresh pages each. The obstacles are visited in the order of their first cell in x and y (a counting sort),
    so that consecutive ones touch neighbouring columns of that array, not random places in it, when it is much
    larger than the caches (``_LOCAL_ORDER_CELLS``; on the 200 x 200 x 50 map with 8000 obstacles, 4.3 M list
    entries, 15 % less time); each cell's list is then sorted back into obstacle order (on paper-map5 that pass
    alone cost as much as the sort saves).
    """
    cx, cy, cz = cells[0], cells[1], cells[2]
    n_cells = cx * cy * cz
    n = aabbs.shape[0]
    start = np.empty(n_cells + 1, dtype=np.int64)
    for c in range(n_cells + 1):  # a loop, not np.zeros: see search_kernels.pad_clearance
        start[c] = 0
    ranges = np.empty((n, 6), dtype=np.int64)
    for o in range(n):
        for k in range(3):
            lo = math.floor((aabbs[o, k] - grow_m - origin[k]) / res)
            hi = math.floor((aabbs[o, k + 3] + grow_m - origin[k]) / res)
            ranges[o, k] = min(max(lo, 0), cells[k] - 1)
            ranges[o, k + 3] = min(max(hi, 0), cells[k] - 1)
    order = np.empty(n, dtype=np.int64)
    local = n_cells > _LOCAL_ORDER_CELLS
    if local:  # a counting sort by the first (x, y) cell
        slab = np.empty(cx * cy + 1, dtype=np.int64)
        for i in range(cx * cy + 1):
            slab[i] = 0
        for o in range(n):
            slab[ranges[o, 0] * cy + ranges[o, 1] + 1] += 1
        for i in range(1, cx * cy + 1):
            slab[i] += slab[i - 1]
        for o in range(n):
            first = ranges[o, 0] * cy + ranges[o, 1]
            order[slab[first]] = o
            slab[first] += 1
    else:
        for o in range(n):
            order[o] = o
    for q in range(n):
        o = order[q]
        for i in range(ranges[o, 0], ranges[o, 3] + 1):
            for j in range(ranges[o, 1], ranges[o, 4] + 1):
                base = (i * cy + j) * cz + 1
                for k in range(ranges[o, 2], ranges[o, 5] + 1):
                    start[base + k] += 1
    for c in range(1, n_cells + 1):
        start[c] += start[c - 1]
    items = np.empty(start[n_cells], dtype=np.int32)
    for q in range(n):  # start[c] is cell c's fill cursor here
        o = order[q]
        for i in range(ranges[o, 0], ranges[o, 3] + 1):
            for j in range(ranges[o, 1], ranges[o, 4] + 1):
                base = (i * cy + j) * cz
                for k in range(ranges[o, 2], ranges[o, 5] + 1):
                    c = base + k
                    items[start[c]] = o
                    start[c] += 1
    for c in range(n_cells, 0, -1):  # each cursor ended at the next cell's start
        start[c] = start[c - 1]
    start[0] = 0
    for c in range(n_cells if local else 0):  # insertion sort of each (short) list into obstacle order
        for q in range(start[c] + 1, start[c + 1]):
            v = items[q]
            p = q - 1
            while p >= start[c] and items[p] > v:
                items[p + 1] = items[p]
                p -= 1
            items[p + 1] = v
    return start, items


@njit(cache=True, nogil=True, inline="always")
def _cell_of(x: float, origin: float, res: float, cells: int) -> int:
    return min(max(math.floor((x - origin) / res), 0), cells - 1)


@njit(cache=True, nogil=True, inline="always")
def _walk_setup(a: float, b: float, origin: float, res: float, cells: int) -> tuple[int, int, int, float, float]:
    """Amanatides-Woo set-up on one axis: ``(cell, end cell, step, t_max, t_delta)``."""
    c = _cell_of(a, origin, res, cells)
    end = _cell_of(b, origin, res, cells)
    d = b - a
    if d > 0.0:
        return c, end, 1, (origin + (c + 1) * res - a) / d, res / d
    if d < 0.0:
        return c, end, -1, (origin + c * res - a) / d, -res / d
    return c, end, 0, math.inf, math.inf


@njit(cache=True, nogil=True, inline="always")
def _cell_clear(
    cell: int,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    r_m: float,
    cell_start: npt.NDArray[np.int64],
    cell_items: npt.NDArray[np.int32],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
    stamps: npt.NDArray[np.int64],
    tag: int,
    scratch: npt.NDArray[np.float64],
) -> bool:
    """The segment keeps ``r_m`` from every obstacle listed in ``cell`` not yet seen by this query."""
    for q in range(cell_start[cell], cell_start[cell + 1]):
        o = cell_items[q] + 0  # int64 (int32 + 0): one signature of segment_distance for every caller
        if stamps[o] == tag:
            continue
        stamps[o] = tag
        if segment_aabb_gap(a, b, aabbs, o) >= r_m:
            continue
        if segment_distance(a, b, kinds[o], params, o, scratch) < r_m - _EPS:
            return False
    return True


@njit_no_refcount
def segment_free(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    r_m: float,
    origin: npt.NDArray[np.float64],
    res: float,
    cells: npt.NDArray[np.int64],
    cell_start: npt.NDArray[np.int64],
    cell_items: npt.NDArray[np.int32],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
    stamps: npt.NDArray[np.int64],
    scratch: npt.NDArray[np.float64],
) -> bool:
    """True when every point of the segment keeps at least ``r_m`` from every obstacle (exact).

    ``stamps`` is scratch of one int per obstacle; its slot ``-1`` past the obstacles holds the query counter.
    ``scratch`` is a work array of 8 floats. Nothing is allocated, so the search can call this per move.
    """
    stamps[-1] += 1
    tag = stamps[-1]
    cx, ex, sx, tx, dx = _walk_setup(a[0], b[0], origin[0], res, cells[0])
    cy, ey, sy, ty, dy = _walk_setup(a[1], b[1], origin[1], res, cells[1])
    cz, ez, sz, tz, dz = _walk_setup(a[2], b[2], origin[2], res, cells[2])
    ny, nz = cells[1], cells[2]
    for _ in range(cells[0] + cells[1] + cells[2] + 3):
        cell = (cx * ny + cy) * nz + cz
        if not _cell_clear(cell, a, b, r_m, cell_start, cell_items, kinds, params, aabbs, stamps, tag, scratch):
            return False
        if cx == ex and cy == ey and cz == ez:
            break
        if tx <= ty and tx <= tz:
            if tx > 1.0:
                break
            if 0 <= cx + sx < cells[0]:
                cx += sx
                tx += dx
            else:
                tx = math.inf  # the rest of the segment lies beyond the outer cell, which lists it (clamped)
        elif ty <= tz:
            if ty > 1.0:
                break
            if 0 <= cy + sy < cells[1]:
                cy += sy
                ty += dy
            else:
                ty = math.inf
        else:
            if tz > 1.0:
                break
            if 0 <= cz + sz < cells[2]:
                cz += sz
                tz += dz
            else:
                tz = math.inf
    return True


@njit(cache=True, nogil=True)
def min_segment_clearance(
    points: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
) -> tuple[float, int, int]:
    """Exact minimum distance from the polyline to all obstacles: ``(distance_m, segment, obstacle)``.

    Bounding-box gaps prune obstacles that cannot beat the best distance so far. ``(inf, -1, -1)`` when there
    are no obstacles.
    """
    best = math.inf
    best_seg = -1
    best_obs = -1
    scratch = np.empty(8)
    for s in range(points.shape[0] - 1):
        a = points[s]
        b = points[s + 1]
        for o in range(kinds.shape[0]):
            if segment_aabb_gap(a, b, aabbs, o) >= best:
                continue
            d = segment_distance(a, b, kinds[o], params, o, scratch)
            if d < best:
                best = d
                best_seg = s
                best_obs = o
    return best, best_seg, best_obs


@njit(cache=True, nogil=True)
def segments_free(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    r_m: float,
    origin: npt.NDArray[np.float64],
    res: float,
    cells: npt.NDArray[np.int64],
    cell_start: npt.NDArray[np.int64],
    cell_items: npt.NDArray[np.int32],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
    stamps: npt.NDArray[np.int64],
    scratch: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """``segment_free`` for each row pair ``a[i]``-``b[i]``."""
    out = np.empty(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        out[i] = segment_free(
            a[i], b[i], r_m, origin, res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch
        )
    return out
