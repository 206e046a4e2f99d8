"""numba kernel of the metaheuristics' graded clearance terms: samples along each leg, trilinear clearance."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["sampled_clearance"]


@njit(cache=True, nogil=True, inline="always")
def _trilinear(x, y, z, origin, step, values):
    nx, ny, nz = values.shape
    fx = min(max((x - origin[0]) / step, 0.0), nx - 1.0)
    fy = min(max((y - origin[1]) / step, 0.0), ny - 1.0)
    fz = min(max((z - origin[2]) / step, 0.0), nz - 1.0)
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    k = min(int(fz), nz - 2)
    tx, ty, tz = fx - i, fy - j, fz - k
    c00 = values[i, j, k] * (1 - tx) + values[i + 1, j, k] * tx
    c01 = values[i, j, k + 1] * (1 - tx) + values[i + 1, j, k + 1] * tx
    c10 = values[i, j + 1, k] * (1 - tx) + values[i + 1, j + 1, k] * tx
    c11 = values[i, j + 1, k + 1] * (1 - tx) + values[i + 1, j + 1, k + 1] * tx
    c0 = c00 * (1 - ty) + c10 * ty
    c1 = c01 * (1 - ty) + c11 * ty
    return c0 * (1 - tz) + c1 * tz


@njit(cache=True, nogil=True)
def sampled_clearance(paths, origin, step, values, band, sample_m):
    """Per polyline of ``(P, n, 3)``: ``integral max(0, band - d) ds`` and ``min d`` over samples about every
    ``sample_m`` along each leg (both end points included), ``d`` interpolated in the ``values`` grid."""
    P, n = paths.shape[0], paths.shape[1]
    pen = np.zeros(P)
    low = np.full(P, math.inf)
    for p in range(P):
        for s in range(n - 1):
            ax, ay, az = paths[p, s, 0], paths[p, s, 1], paths[p, s, 2]
            dx, dy, dz = paths[p, s + 1, 0] - ax, paths[p, s + 1, 1] - ay, paths[p, s + 1, 2] - az
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            count = max(math.ceil(length / sample_m), 1)
            ds = length / count
            for q in range(count + 1):
                t = q / count
                d = _trilinear(ax + t * dx, ay + t * dy, az + t * dz, origin, step, values)
                if d < low[p]:
                    low[p] = d
                if d < band:
                    pen[p] += (band - d) * ds
    return pen, low
