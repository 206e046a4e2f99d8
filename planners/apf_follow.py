"""The path-following static rollout of the APF shield: fly a candidate for ``hold_s``, then pursue the global
path's carrot while braking to rest along it (numba).

Why: the shield's first backup manoeuvre ("hold the candidate, then brake straight", ``apf_kernels``) is the
right proof that a stop stays possible in the open, but on a path that bends round a wall at ``r_safe`` a straight
braking line from a vehicle flying the bend leaves the path on the outside of the turn's chord and into the wall
the path bends round: following the path is judged unsafe, the shield steps in 10-20 times a second and the
vehicle crawls along the wall (T3 dense-mixed timeouts, ``benchmarks/results/avoid-bench-1000``). The second
backup is what the avoider really does next: pursue the carrot on the path (the field's attraction, NOTES on
eq. 26: a look-ahead point on the local tangent ahead of the vehicle's projection) at a speed that falls by the
acceleration limit every step, with every limit applied by ``shape_velocity``. The shield keeps a candidate when
either backup keeps the static margins (the larger margin counts).

Frames and units: local ENU metres, m/s, seconds. The path comes as its vertices ``(M, 3)``, unit tangents
``(M-1, 3)`` and cumulative arc length ``(M,)`` (``planners.apf_field.Guide``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from planners.apf_kernels import _static_margin, shape_velocity

__all__ = ["follow_margins"]

_MAX_STEPS = 400  # 40 s at the default 0.1 s step: far beyond any stop from the speed limit


@njit(cache=True, nogil=True, inline="always")
def _point_at(
    s: float, pts: npt.NDArray[np.float64], tan: npt.NDArray[np.float64], arc: npt.NDArray[np.float64], i: int
) -> tuple[float, float, float]:
    """The path point at arc length ``s`` (clamped), searching forward from segment ``i``."""
    n = tan.shape[0]
    s = min(max(s, 0.0), float(arc[n]))
    while i < n - 1 and arc[i + 1] <= s:
        i += 1
    while i > 0 and arc[i] > s:
        i -= 1
    u = s - arc[i]
    return pts[i, 0] + tan[i, 0] * u, pts[i, 1] + tan[i, 1] * u, pts[i, 2] + tan[i, 2] * u


@njit(cache=True, nogil=True)
def _project(
    x: float,
    y: float,
    z: float,
    pts: npt.NDArray[np.float64],
    tan: npt.NDArray[np.float64],
    arc: npt.NDArray[np.float64],
    lo: float,
    hi: float,
) -> tuple[float, int, float, float, float]:
    """Arc length, segment and foot of the path point nearest ``(x, y, z)`` within ``[lo, hi]`` of arc length."""
    n = tan.shape[0]
    best, best_s, best_i = math.inf, lo, 0
    fx, fy, fz = pts[0, 0], pts[0, 1], pts[0, 2]
    for i in range(n):
        if arc[i + 1] < lo:
            continue
        if arc[i] > hi:
            break
        seg = arc[i + 1] - arc[i]
        u = (x - pts[i, 0]) * tan[i, 0] + (y - pts[i, 1]) * tan[i, 1] + (z - pts[i, 2]) * tan[i, 2]
        u = min(max(u, lo - arc[i], 0.0), min(hi - arc[i], seg))
        u = min(max(u, 0.0), seg)
        qx, qy, qz = pts[i, 0] + tan[i, 0] * u, pts[i, 1] + tan[i, 1] * u, pts[i, 2] + tan[i, 2] * u
        d = (qx - x) ** 2 + (qy - y) ** 2 + (qz - z) ** 2
        if d < best:
            best, best_s, best_i, fx, fy, fz = d, arc[i] + u, i, qx, qy, qz
    return best_s, best_i, fx, fy, fz


@njit(cache=True, nogil=True)
def _follow_one(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    cx: float,
    cy: float,
    cz: float,
    limits: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
    pts: npt.NDArray[np.float64],
    tan: npt.NDArray[np.float64],
    arc: npt.NDArray[np.float64],
    follow: npt.NDArray[np.float64],
) -> float:
    """The smallest static margin of one candidate held for ``hold_s``, then braked along the path's carrot."""
    max_speed, max_accel, yaw_rate, slope = limits[0], limits[1], limits[2], limits[3]
    need_m, fence = limits[4], limits[5:8]
    dt, hold_s = timing[0], timing[1]
    lag = timing[3] / dt if timing.shape[0] > 3 else 0.0
    s_now, carrot_min, carrot_time, tangent_m, tangent_time = follow[0], follow[1], follow[2], follow[3], follow[4]
    dv, turn = max_accel * dt, yaw_rate * dt
    length = arc[arc.shape[0] - 1]
    x, y, z = p0[0], p0[1], p0[2]
    vx, vy, vz = v0[0], v0[1], v0[2]
    stat = math.inf
    for j in range(1, _MAX_STEPS + 1):
        t = j * dt
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        if t <= hold_s + 1e-9:
            vx, vy, vz = shape_velocity(cx, cy, cz, vx, vy, vz, max_speed, dv, turn, slope)
        else:
            if speed <= 1e-6:
                break
            s_now, i, fx, fy, fz = _project(x, y, z, pts, tan, arc, s_now - 0.5, s_now + 2.0 * speed * dt + 1.0)
            ax, ay, az = _point_at(s_now + tangent_m + tangent_time * speed, pts, tan, arc, i)
            ex, ey, ez = ax - fx, ay - fy, az - fz
            norm = math.sqrt(ex * ex + ey * ey + ez * ez)
            if norm < 1e-9 or s_now >= length - 1e-6:
                ex, ey, ez, norm = tan[tan.shape[0] - 1, 0], tan[tan.shape[0] - 1, 1], tan[tan.shape[0] - 1, 2], 1.0
            ahead = min(max(carrot_min, carrot_time * speed), max(length - s_now, 0.0))
            kx = fx + ex / norm * ahead - x
            ky = fy + ey / norm * ahead - y
            kz = fz + ez / norm * ahead - z
            dist = math.sqrt(kx * kx + ky * ky + kz * kz)
            target = max(speed - dv, 0.0)
            if dist < 1e-9 or target <= 1e-6:
                wx, wy, wz = 0.0, 0.0, 0.0
            else:
                wx, wy, wz = kx / dist * target, ky / dist * target, kz / dist * target
            vx, vy, vz = shape_velocity(wx, wy, wz, vx, vy, vz, max_speed, dv, turn, slope)
        ax, ay, az = x, y, z
        x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
        share = 1.0 if j > 1 else 0.5  # as ``apf_kernels._static_one``: of the first step its future half
        stat = min(stat, _static_margin(ax, ay, az, x, y, z, kinds, params, lower, upper, need_m, fence, share, lag))
    return stat


@njit(cache=True, nogil=True)
def follow_margins(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    candidates: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
    pts: npt.NDArray[np.float64],
    tan: npt.NDArray[np.float64],
    arc: npt.NDArray[np.float64],
    follow: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """The path-following static margin of each candidate, ``(K,)`` (m; negative = violated).

    ``limits`` and ``timing`` as ``apf_kernels.rollout_margins``; ``follow`` = (arc length of the vehicle's
    projection now, carrot_min_m, carrot_time_s, tangent_m, tangent_time_s), the carrot rule of ``planners.apf``.
    A rollout that has not stopped within 400 steps counts its margin so far (a stop from the speed limit takes
    a few seconds)."""
    out = np.empty(candidates.shape[0])
    for k in range(candidates.shape[0]):
        out[k] = _follow_one(
            p0, v0, candidates[k, 0], candidates[k, 1], candidates[k, 2], limits, kinds, params, lower, upper,
            timing, pts, tan, arc, follow,
        )  # fmt: skip
    return out
