"""numba kernels of the APF avoider: limit shaping of a velocity command, nearest static surface, safety rollouts.

Frames and units: local ENU metres and m/s, times in seconds. Obstacles come packed as in ``planners.geometry``
(``kinds``, ``params``); moving tracks as ``(N, 3)`` positions and velocities at the query time and ``(N,)`` radii
and uncertainty radii.

``shape_velocity`` turns a wanted velocity into one the vehicle model of ``sim/vehicle.py`` can fly from the
previous command without clipping: within the pitch cone ``|v_z| <= slope * |v_h|``, the speed limit, a course
change of at most ``turn_rad`` and a velocity change of at most ``dv_mps``. The course limit is applied before the
acceleration limit, so the result lies on the segment between the previous command and a vector within the
reachable course (and while the course is limited the speed grows by at most the squared cosine of the
remaining course error's share of the acceleration). The pitch cone is not convex, so the
pitch and acceleration limits are then re-imposed in turn a few times (the excess shrinks quadratically with the
course change, which is small). When the wanted velocity points backwards it is nearer to brake along the current
course than to turn at the course-rate limit; the kernel takes whichever ends nearer to the wanted velocity.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from planners.geometry import BOX, CYLINDER

__all__ = [
    "band_force",
    "dynamic_margins",
    "nearest_static",
    "rollout_margins",
    "shape",
    "shape_velocity",
    "static_margins",
    "violation_times",
    "warm_up",
]

_MIN_COURSE_SPEED = 1e-3  # the simulator's threshold below which a horizontal course is undefined


@njit(cache=True, nogil=True, inline="always")
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, nogil=True, inline="always")
def _clip_pitch(vx: float, vy: float, vz: float, slope: float) -> float:
    bound = slope * math.hypot(vx, vy)
    return min(max(vz, -bound), bound)


@njit(cache=True, nogil=True)
def shape_velocity(
    wx: float,
    wy: float,
    wz: float,
    px: float,
    py: float,
    pz: float,
    max_speed: float,
    dv_mps: float,
    turn_rad: float,
    slope: float,
) -> tuple[float, float, float]:
    """The velocity nearest the wanted ``w`` reachable from the previous command ``p`` within every limit."""
    wz = _clip_pitch(wx, wy, wz, slope)
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if norm > max_speed:
        scale = max_speed / norm
        wx, wy, wz = wx * scale, wy * scale, wz * scale
    wanted_x, wanted_y, wanted_z = wx, wy, wz
    hp, hw = math.hypot(px, py), math.hypot(wx, wy)
    if hp >= _MIN_COURSE_SPEED and hw >= _MIN_COURSE_SPEED:
        course_p = math.atan2(py, px)
        turn = _wrap(math.atan2(wy, wx) - course_p)
        if abs(turn) > turn_rad:
            # turning at the limit: along the reachable course, at the wanted speed's projection on it, and faster
            # than now only by that share of the acceleration (speeding up along a course far from the wanted one
            # would carry the vehicle further the way it no longer wants to go; never speeding up while turning
            # would leave a slow vehicle slow as long as the field keeps turning)
            course = course_p + math.copysign(turn_rad, turn)
            share = math.cos(min(abs(turn) - turn_rad, 0.5 * math.pi))
            h_new = min(hw * share, hp + dv_mps * share * share)
            wx, wy = h_new * math.cos(course), h_new * math.sin(course)
            wz = min(max(wz, -slope * h_new), slope * h_new)
    # candidate 1: towards the (course-limited) wanted velocity
    dx, dy, dz = wx - px, wy - py, wz - pz
    step = math.sqrt(dx * dx + dy * dy + dz * dz)
    f = 1.0 if step <= dv_mps else dv_mps / step
    ax, ay, az = px + dx * f, py + dy * f, pz + dz * f
    # candidate 2: brake along the current velocity (keeps course and climb angle)
    speed = math.sqrt(px * px + py * py + pz * pz)
    g = max(0.0, 1.0 - dv_mps / speed) if speed > 0.0 else 0.0
    bx, by, bz = px * g, py * g, pz * g
    da = (ax - wanted_x) ** 2 + (ay - wanted_y) ** 2 + (az - wanted_z) ** 2
    db = (bx - wanted_x) ** 2 + (by - wanted_y) ** 2 + (bz - wanted_z) ** 2
    if db < da:
        ax, ay, az = bx, by, bz
    # The pitch cone is not convex: re-impose it, then the acceleration limit, a few times (the excess shrinks
    # quadratically with the course change, which is small).
    for _ in range(4):
        az = _clip_pitch(ax, ay, az, slope)
        dx, dy, dz = ax - px, ay - py, az - pz
        step = math.sqrt(dx * dx + dy * dy + dz * dz)
        if step <= dv_mps:
            break
        f = dv_mps / step
        ax, ay, az = px + dx * f, py + dy * f, pz + dz * f
    return ax, ay, _clip_pitch(ax, ay, az, slope)


@njit(cache=True, nogil=True, inline="always")
def _nearest_one(
    px: float, py: float, pz: float, kind: int, P: npt.NDArray[np.float64], o: int
) -> tuple[float, float, float, float]:
    """Distance to one solid and its nearest point."""
    if kind == BOX:
        qx = min(max(px, P[o, 0]), P[o, 3])
        qy = min(max(py, P[o, 1]), P[o, 4])
        qz = min(max(pz, P[o, 2]), P[o, 5])
    elif kind == CYLINDER:
        rx, ry = px - P[o, 0], py - P[o, 1]
        radial = math.hypot(rx, ry)
        if radial > P[o, 2]:
            qx, qy = P[o, 0] + rx * P[o, 2] / radial, P[o, 1] + ry * P[o, 2] / radial
        else:
            qx, qy = px, py
        qz = min(max(pz, P[o, 3]), P[o, 4])
    else:
        rx, ry, rz = px - P[o, 0], py - P[o, 1], pz - P[o, 2]
        dist = math.sqrt(rx * rx + ry * ry + rz * rz)
        if dist > P[o, 3]:
            s = P[o, 3] / dist
            qx, qy, qz = P[o, 0] + rx * s, P[o, 1] + ry * s, P[o, 2] + rz * s
        else:
            qx, qy, qz = px, py, pz
    ex, ey, ez = px - qx, py - qy, pz - qz
    return math.sqrt(ex * ex + ey * ey + ez * ez), qx, qy, qz


@njit(cache=True, nogil=True)
def nearest_static(
    px: float, py: float, pz: float, kinds: npt.NDArray[np.int64], params: npt.NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """Distance (m) from the point to the nearest static solid and that solid's nearest point (``inf`` if none)."""
    best, bx, by, bz = math.inf, px, py, pz
    for o in range(kinds.shape[0]):
        d, qx, qy, qz = _nearest_one(px, py, pz, kinds[o], params, o)
        if d < best:
            best, bx, by, bz = d, qx, qy, qz
    return best, bx, by, bz


@njit(cache=True, nogil=True, inline="always")
def _segment_clearance(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    share: float,
    approach_s: float,
) -> float:
    """A lower bound of the distance to every solid over the last ``share`` of the segment from ``a`` to ``b``,
    less ``approach_s`` times the speed at which the step closes on it.

    Every solid is convex, so its distance ``d`` is convex with unit gradient ``g = (b - q) / d`` at ``b`` (``q``
    the nearest point): ``d(b + t (a - b)) >= d(b) + t g . (a - b)`` (the supporting plane). Flying past a wall
    keeps ``g . (a - b)`` near 0 and the bound at ``d(b)``, where the Lipschitz bound ``d(b) - |a - b| / 2`` would
    take half a step off the clearance of a vehicle that follows a path at ``r_safe`` (at 2 m/s and 0.1 s steps,
    10 cm: more than the static tolerance, so following such a path was judged unsafe). The vehicle follows the
    rolled-out commands late (its position controller), so a step that closes on a solid at speed ``c`` (m/s,
    the step's length over ``dt`` along ``-g``) counts ``approach_s * c`` nearer: a margin for flying at a wall and
    braking, none for flying along it."""
    best = math.inf
    ex, ey, ez = ax - bx, ay - by, az - bz
    for o in range(kinds.shape[0]):
        d, qx, qy, qz = _nearest_one(bx, by, bz, kinds[o], params, o)
        if d > 1e-9:
            slope = ((bx - qx) * ex + (by - qy) * ey + (bz - qz) * ez) / d  # -(closing distance of the step)
            d += share * min(slope, 0.0) - approach_s * max(slope, 0.0)
        best = min(best, d)
    return best


@njit(cache=True, nogil=True, inline="always")
def _static_margin(
    ax: float,
    ay: float,
    az: float,
    x: float,
    y: float,
    z: float,
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    need_m: float,
    fence: npt.NDArray[np.float64],
    share: float,
    approach: float,
) -> float:
    """The static margin of the step from ``a`` to ``(x, y, z)`` (its last ``share``; the fence is linear, so its
    margin is smallest at a sample); ``approach`` = lag / dt (``_segment_clearance``)."""
    d = _segment_clearance(ax, ay, az, x, y, z, kinds, params, share, approach)
    # a step towards a side of the fence counts the lag's distance nearer, as on a solid
    lx, ly, lz = approach * (x - ax), approach * (y - ay), approach * (z - az)
    margin = min(d - need_m, x - lower[0] - fence[0] + min(lx, 0.0), upper[0] - fence[0] - x - max(lx, 0.0))
    margin = min(margin, y - lower[1] - fence[0] + min(ly, 0.0), upper[1] - fence[0] - y - max(ly, 0.0))
    return min(margin, upper[2] - fence[1] - z - max(lz, 0.0), z - lower[2] - fence[2] + min(lz, 0.0))  # type: ignore[no-any-return]


@njit(cache=True, nogil=True)
def _dynamic_one(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    cx: float,
    cy: float,
    cz: float,
    limits: npt.NDArray[np.float64],
    track_pos: npt.NDArray[np.float64],
    track_vel: npt.NDArray[np.float64],
    track_need: npt.NDArray[np.float64],
    track_grow: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> float:
    """The smallest dynamic margin of one candidate held for ``horizon_s`` (see ``rollout_margins``)."""
    max_speed, max_accel, yaw_rate, slope = limits[0], limits[1], limits[2], limits[3]
    dt, horizon_s = timing[0], timing[2]
    grow_cap = timing[4] if timing.shape[0] > 4 else math.inf  # the tubes stop growing after this (s)
    dv, turn = max_accel * dt, yaw_rate * dt
    steps = math.ceil(horizon_s / dt - 1e-9)
    x, y, z = p0[0], p0[1], p0[2]
    vx, vy, vz = v0[0], v0[1], v0[2]
    dyn = math.inf
    for j in range(1, steps + 1):
        vx, vy, vz = shape_velocity(cx, cy, cz, vx, vy, vz, max_speed, dv, turn, slope)
        x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
        t = j * dt
        for i in range(track_pos.shape[0]):
            ox = track_pos[i, 0] + track_vel[i, 0] * t - x
            oy = track_pos[i, 1] + track_vel[i, 1] * t - y
            oz = track_pos[i, 2] + track_vel[i, 2] * t - z
            m = math.sqrt(ox * ox + oy * oy + oz * oz) - track_need[i] - track_grow[i] * min(t, grow_cap)
            dyn = min(dyn, m)
    return dyn


@njit(cache=True, nogil=True)
def _violation_one(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    cx: float,
    cy: float,
    cz: float,
    limits: npt.NDArray[np.float64],
    track_pos: npt.NDArray[np.float64],
    track_vel: npt.NDArray[np.float64],
    track_need: npt.NDArray[np.float64],
    track_grow: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> float:
    """The first time (s) at which one candidate, rolled out as in ``_dynamic_one``, enters a track's tube
    (``inf`` if it never does within ``horizon_s``)."""
    max_speed, max_accel, yaw_rate, slope = limits[0], limits[1], limits[2], limits[3]
    dt, horizon_s = timing[0], timing[2]
    grow_cap = timing[4] if timing.shape[0] > 4 else math.inf
    dv, turn = max_accel * dt, yaw_rate * dt
    steps = math.ceil(horizon_s / dt - 1e-9)
    x, y, z = p0[0], p0[1], p0[2]
    vx, vy, vz = v0[0], v0[1], v0[2]
    for j in range(1, steps + 1):
        vx, vy, vz = shape_velocity(cx, cy, cz, vx, vy, vz, max_speed, dv, turn, slope)
        x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
        t = j * dt
        for i in range(track_pos.shape[0]):
            ox = track_pos[i, 0] + track_vel[i, 0] * t - x
            oy = track_pos[i, 1] + track_vel[i, 1] * t - y
            oz = track_pos[i, 2] + track_vel[i, 2] * t - z
            if math.sqrt(ox * ox + oy * oy + oz * oz) < track_need[i] + track_grow[i] * min(t, grow_cap):
                return float(t)
    return math.inf


@njit(cache=True, nogil=True)
def violation_times(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    candidates: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    track_pos: npt.NDArray[np.float64],
    track_vel: npt.NDArray[np.float64],
    track_need: npt.NDArray[np.float64],
    track_grow: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """For each candidate, the first time it enters a track's tube (``inf``: never within the horizon), ``(K,)``:
    when no candidate is safe, the one that stays out longest leaves the most time to the next ticks (a margin
    taken over the whole horizon would let a far, uncertain violation outweigh an imminent one)."""
    out = np.empty(candidates.shape[0])
    for k in range(candidates.shape[0]):
        out[k] = _violation_one(
            p0, v0, candidates[k, 0], candidates[k, 1], candidates[k, 2], limits, track_pos, track_vel,
            track_need, track_grow, timing,
        )  # fmt: skip
    return out


@njit(cache=True, nogil=True)
def _static_one(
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
) -> float:
    """The smallest static margin of one candidate held for ``hold_s`` and then braked to rest."""
    max_speed, max_accel, yaw_rate, slope = limits[0], limits[1], limits[2], limits[3]
    need_m, fence = limits[4], limits[5:8]
    dt, hold_s = timing[0], timing[1]
    lag = timing[3] / dt if timing.shape[0] > 3 else 0.0
    dv, turn = max_accel * dt, yaw_rate * dt
    x, y, z = p0[0], p0[1], p0[2]
    vx, vy, vz = v0[0], v0[1], v0[2]
    stat = math.inf  # the future only: a vehicle already too near must still be able to pick the way out
    j = 0
    while True:
        j += 1
        t = j * dt
        if t <= hold_s + 1e-9:
            vx, vy, vz = shape_velocity(cx, cy, cz, vx, vy, vz, max_speed, dv, turn, slope)
        else:
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            if speed <= 1e-9 or j > 10_000:
                break
            g = max(0.0, 1.0 - dv / speed)
            vx, vy, vz = vx * g, vy * g, vz * g
        ax, ay, az = x, y, z
        x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
        # the whole step, bounded exactly enough (``_segment_clearance``) that a fast escape sampled every dt
        # cannot slip past a corner between samples; of the first step only its second half (the future)
        share = 1.0 if j > 1 else 0.5
        stat = min(stat, _static_margin(ax, ay, az, x, y, z, kinds, params, lower, upper, need_m, fence, share, lag))
    return stat


@njit(cache=True, nogil=True)
def dynamic_margins(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    candidates: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    track_pos: npt.NDArray[np.float64],
    track_vel: npt.NDArray[np.float64],
    track_need: npt.NDArray[np.float64],
    track_grow: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """The dynamic margin of each candidate (the second column of ``rollout_margins``), ``(K,)``."""
    out = np.empty(candidates.shape[0])
    for k in range(candidates.shape[0]):
        out[k] = _dynamic_one(
            p0, v0, candidates[k, 0], candidates[k, 1], candidates[k, 2], limits, track_pos, track_vel,
            track_need, track_grow, timing,
        )  # fmt: skip
    return out


@njit(cache=True, nogil=True)
def static_margins(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    candidates: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """The static margin of each candidate (the first column of ``rollout_margins``), ``(K,)``."""
    out = np.empty(candidates.shape[0])
    for k in range(candidates.shape[0]):
        out[k] = _static_one(
            p0, v0, candidates[k, 0], candidates[k, 1], candidates[k, 2], limits, kinds, params, lower, upper, timing
        )
    return out


@njit(cache=True, nogil=True)
def rollout_margins(
    p0: npt.NDArray[np.float64],
    v0: npt.NDArray[np.float64],
    candidates: npt.NDArray[np.float64],
    limits: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    track_pos: npt.NDArray[np.float64],
    track_vel: npt.NDArray[np.float64],
    track_need: npt.NDArray[np.float64],
    track_grow: npt.NDArray[np.float64],
    timing: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """Worst static and dynamic margins of each candidate velocity over a short look-ahead.

    ``limits`` = (max_speed, max_accel, max_yaw_rate, pitch_slope, static_need_m, fence_side_m, fence_top_m,
    fence_floor_m); ``timing`` = (dt_s, hold_static_s, horizon_s[, lag_s[, grow_cap_s]]). Static: the vehicle
    flies the candidate for ``hold_static_s`` then brakes to a stop (both with the limits applied step by step); its
    distance to every solid must stay >= ``static_need_m``, and it must stay the fence margins inside the bounds'
    sides, ceiling and floor. Dynamic: it flies the candidate for ``horizon_s``; each track moves at constant
    velocity and must keep a centre distance >= ``track_need + track_grow * min(t, grow_cap_s)``. Returns
    ``(K, 2)``: the smallest static and dynamic margins (m; negative = violated).
    """
    out = np.empty((candidates.shape[0], 2))
    out[:, 0] = static_margins(p0, v0, candidates, limits, kinds, params, lower, upper, timing)
    out[:, 1] = dynamic_margins(p0, v0, candidates, limits, track_pos, track_vel, track_need, track_grow, timing)
    return out


def shape(
    want: npt.NDArray[np.float64],
    previous: npt.NDArray[np.float64],
    max_speed: float,
    dv_mps: float,
    turn_rad: float,
    slope: float,
) -> npt.NDArray[np.float64]:
    """``shape_velocity`` on 3-vectors."""
    w, v = [float(x) for x in want], [float(x) for x in previous]
    out = shape_velocity(w[0], w[1], w[2], v[0], v[1], v[2], max_speed, dv_mps, turn_rad, slope)
    return np.array(out, dtype=np.float64)


def warm_up() -> None:
    """Load (or compile) every kernel a control tick calls once, with the argument types the avoider passes, so
    that a control loop never stalls on a first call (a compile holds the interpreter lock for seconds: a service
    flying in its own process lost its vehicle's heartbeat to one). ``tests/planners/test_apf_warm_up.py`` flies
    episodes after it and checks that nothing more is loaded."""
    from planners.apf_follow import follow_margins  # it imports this module
    from planners.apf_reach import turn_kernel

    kinds, params = np.zeros(1, dtype=np.int64), np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]])
    p0, v0, cands = np.full(3, 2.0), np.zeros(3), np.ones((1, 3))
    limits = np.array([5.0, 3.0, 1.5, 1.0, 0.5, 0.1, 0.5, 0.05])
    lower, upper, timing = np.zeros(3), np.full(3, 10.0), np.array([0.1, 0.5, 1.0, 0.2])
    tracks = (np.zeros((1, 3)), np.zeros((1, 3)), np.ones(1), np.zeros(1))
    shape(np.ones(3), np.zeros(3), 1.0, 0.1, 0.1, 1.0)
    nearest_static(2.0, 2.0, 2.0, kinds, params)
    band_force(np.full(3, 1.2), np.full(3, 1.3), kinds, params, 0.5, 0.1, 1.0)
    rollout_margins(p0, v0, cands, limits, kinds, params, lower, upper, *tracks, timing)
    static_margins(p0, v0, cands, limits, kinds, params, lower, upper, timing)
    dynamic_margins(p0, v0, cands, limits, *tracks, timing)
    violation_times(p0, v0, cands, limits, *tracks, timing)
    turn_kernel(np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1), np.ones((1, 3)), 3.0, 1.0, 0.3, 3.0)
    path = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0]])
    tangents = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    follow = np.array([0.0, 1.0, 0.5, 1.0, 0.5])
    follow_margins(
        p0, v0, cands, limits, kinds, params, lower, upper, timing, path, tangents, np.array([0.0, 5.0]), follow
    )


@njit(cache=True, nogil=True)
def band_force(
    p: npt.NDArray[np.float64],
    foot: npt.NDArray[np.float64],
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    r_safe_m: float,
    band_m: float,
    eta: float,
) -> npt.NDArray[np.float64]:
    """The thin static band, summed over every obstacle: obstacle ``o`` repels (eq. 24 with ``d0 = band``) only
    when the vehicle is nearer to it than ``ref = min(r_safe, d(foot, o))``, its path point's own clearance, with
    ``rho = d - (ref - band)``: nothing on or outside the path's clearance (a force there stalls the vehicle in
    dense maps, where the path runs at ``r_safe`` from many obstacles), a push back inside it. Summed (not the
    nearest only) so that between two walls the pushes balance instead of flipping from wall to wall."""
    out = np.zeros(3)
    d0 = band_m
    for o in range(kinds.shape[0]):
        d, qx, qy, qz = _nearest_one(p[0], p[1], p[2], kinds[o], params, o)
        if d <= 1e-9 or d >= r_safe_m:
            continue
        df, _, _, _ = _nearest_one(foot[0], foot[1], foot[2], kinds[o], params, o)
        ref = min(r_safe_m, df)
        rho = d - (ref - band_m)
        if rho >= d0:
            continue
        r = max(rho, 0.01)
        magnitude = eta * (1.0 / r - 1.0 / d0) / (r * r)
        out[0] += magnitude * (p[0] - qx) / d
        out[1] += magnitude * (p[1] - qy) / d
        out[2] += magnitude * (p[2] - qz) / d
    return out
