"""The force terms of the APF avoider and the guide path they pull along (paper Sec. 5, corrected per NOTES).

All functions are pure, on local ENU metres. Forces are returned **divided by the distance to the goal**: every
term of the paper's eqs. 22, 24 and 26 carries the factor ``||p_n - p||``, so it cancels in the direction and the
speed is set separately (``planners.apf``). With ``e`` unit vectors and ``rho`` a surface distance:

- goal: ``eta_goal * e_goal`` (eq. 22/23);
- trajectory: ``eta_path * min(||p_tra - p||, d1) * e_tra`` (eq. 26/27, saturated at ``d1`` instead of dropping
  to zero, NOTES), where the carrot ``p_tra`` lies ``L`` ahead of the vehicle's projection on the path along the
  local tangent: on the path it pulls along the path, off it back onto it, and, unlike a carrot on the curve, it
  never cuts the inside of a bend (where the obstacle that made the bend is);
- repulsion of a moving track: eq. 24, ``eta_rep * (1/rho - 1/d0) / rho^2`` for ``rho < d0``. In the paper
  (``repulsion="position"``) ``rho`` is today's surface distance and ``e`` points away from the track; the
  velocity-aware form takes ``rho`` and ``e`` at the **closest approach** of the relative motion within a horizon
  (the miss vector ``dp + dv * t_c``), so that a track that will cross the vehicle's way repels before it is near;
- static obstacles repel only in a thin band near ``r_safe`` (NOTES: the global path already runs at ``r_safe``).

The guide: the path parameterised by arc length, with a course-rate-limited speed at every vertex (the same corner
rule as the simulator's mission guidance, ``sim/guidance.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.apf_kernels import nearest_static

__all__ = [
    "Guide",
    "attraction",
    "blocking_tracks",
    "eq24_magnitude",
    "make_guide",
    "norm3",
    "repulsion_position",
    "repulsion_velocity",
    "row_norms",
    "static_band",
]

Vec = npt.NDArray[np.float64]

_RHO_MIN_M = 0.05  # eq. 24 is singular at contact: beyond this the repulsion is simply very large


def norm3(v: Vec) -> float:
    """Euclidean norm of one vector (cheaper than ``np.linalg.norm`` on a 3-vector)."""
    return math.sqrt(float(np.dot(v, v)))


def row_norms(a: Vec) -> Vec:
    """Euclidean norm of each row of an ``(N, 3)`` array."""
    return np.asarray(np.sqrt(np.einsum("ij,ij->i", a, a)))


def _unit(v: Vec) -> Vec:
    norm = norm3(v)
    return v / norm if norm > 1e-12 else np.zeros(3)


@dataclass(frozen=True, kw_only=True, eq=False)
class Guide:
    """A path parameterised by arc length: ``points_enu_m`` (M, 3), cumulative ``s_m`` (M,), unit ``tangents``
    (M-1, 3) and ``corner_speed_mps`` (M,) the largest speed at each vertex (0 at the goal)."""

    points_enu_m: Vec
    s_m: Vec
    tangents: Vec
    corner_speed_mps: Vec
    yaw_rate_rad_s: float
    tolerance_m: float

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def goal_enu_m(self) -> Vec:
        return np.asarray(self.points_enu_m[-1])

    def point_at(self, s_m: float) -> Vec:
        """The path point at arc length ``s_m`` (clamped to the path)."""
        s = min(max(s_m, 0.0), self.length_m)
        i = min(max(int(np.searchsorted(self.s_m, s, side="right")) - 1, 0), len(self.tangents) - 1)
        return np.asarray(self.points_enu_m[i] + self.tangents[i] * (s - self.s_m[i]))

    def points_at(self, s_m: Vec) -> Vec:
        """``point_at`` for an array of arc lengths."""
        s = np.clip(np.asarray(s_m, dtype=np.float64), 0.0, self.length_m)
        i = np.clip(np.searchsorted(self.s_m, s, side="right") - 1, 0, len(self.tangents) - 1)
        return np.asarray(self.points_enu_m[i] + self.tangents[i] * (s - self.s_m[i])[:, None])

    def project(self, p: Vec, s_prev_m: float, back_m: float, ahead_m: float) -> tuple[float, Vec]:
        """Arc length and foot of the point nearest ``p`` among the path within ``[s_prev - back, s_prev + ahead]``
        (a window, so that a path that comes back near itself cannot make the projection jump)."""
        lo, hi = s_prev_m - back_m, s_prev_m + ahead_m
        start, end = self.s_m[:-1], self.s_m[1:]
        idx = np.nonzero((end >= lo) & (start <= hi))[0]
        if idx.size == 0:
            idx = np.array([len(self.tangents) - 1])
        a, t = self.points_enu_m[idx], self.tangents[idx]
        seg_len = end[idx] - start[idx]
        along = np.clip(np.einsum("ij,ij->i", p - a, t), 0.0, seg_len)
        along = np.clip(along, lo - start[idx], hi - start[idx])
        along = np.clip(along, 0.0, seg_len)
        feet = a + t * along[:, None]
        k = int(np.argmin(np.einsum("ij,ij->i", feet - p, feet - p)))
        return float(start[idx[k]] + along[k]), np.asarray(feet[k])

    def speed_limit_mps(self, s_m: float, brake_mps2: float, *, goal: bool = True) -> float:
        """The largest speed at ``s_m`` from which every vertex ahead can be reached at its corner speed
        (``goal=False``: every vertex but the last, whose speed is 0; ``inf`` when none is ahead)."""
        ahead = self.s_m > s_m + 1e-9
        if not goal:
            ahead[-1] = False
        if not np.any(ahead):
            return 0.0 if goal else math.inf
        reach = np.sqrt(self.corner_speed_mps[ahead] ** 2 + 2.0 * brake_mps2 * (self.s_m[ahead] - s_m))
        return float(np.min(reach))


def make_guide(
    path_enu_m: Vec,
    max_yaw_rate_rad_s: float,
    tolerance_m: float = 0.2,
    window_m: float = 1.0,
    floor_mps: float = 0.25,
) -> Guide:
    """The guide of a path (repeated points dropped). A smoothed corner is many small vertices: the corner speed
    of a vertex takes the total turn ``theta`` of the path within ``window_m`` around it and is the speed whose
    turn radius ``v / yaw_rate`` cuts or overshoots that corner by at most ``tolerance_m``:
    ``yaw_rate * tolerance / tan(theta / 2)`` (the simulator's mission guidance uses the same rule), but at least
    ``floor_mps`` (a hairpin of a re-planned path would otherwise be crawled through at centimetres per second)."""
    pts = np.asarray(path_enu_m, dtype=np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        raise ValueError("path_enu_m: must have at least one point")
    keep = np.concatenate(([True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9))
    pts = pts[keep]
    if pts.shape[0] == 1:
        pts = np.vstack([pts, pts + np.array([1e-6, 0.0, 0.0])])
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    tangents = seg / lengths[:, None]
    s = np.concatenate(([0.0], np.cumsum(lengths)))
    corner = np.full(pts.shape[0], math.inf)
    corner[-1] = 0.0
    if pts.shape[0] > 2:
        turn = np.arccos(np.clip(np.einsum("ij,ij->i", tangents[:-1], tangents[1:]), -1.0, 1.0))
        at = s[1:-1]
        for i in range(len(turn)):
            near = np.abs(at - at[i]) <= 0.5 * window_m
            theta = min(float(np.sum(turn[near])), 3.0)
            if theta > 1e-6:
                corner[i + 1] = max(max_yaw_rate_rad_s * tolerance_m / math.tan(theta / 2.0), floor_mps)
    return Guide(
        points_enu_m=pts,
        s_m=s,
        tangents=tangents,
        corner_speed_mps=corner,
        yaw_rate_rad_s=max_yaw_rate_rad_s,
        tolerance_m=tolerance_m,
    )


def eq24_magnitude(rho_m: Vec, eta: float, d0_m: float) -> Vec:
    """Eq. 24 divided by the goal distance: ``eta (1/rho - 1/d0) / rho^2`` for ``rho < d0``, else 0."""
    rho = np.maximum(rho_m, _RHO_MIN_M)
    return np.where(rho_m < d0_m, eta * (1.0 / rho - 1.0 / d0_m) / rho**2, 0.0)


def attraction(p: Vec, goal: Vec, carrot: Vec, eta_goal: float, eta_path: float, d1_m: float) -> Vec:
    """Goal plus saturated trajectory attraction (eqs. 22 and 26 per term, divided by the goal distance)."""
    to_carrot = carrot - p
    return eta_goal * _unit(goal - p) + eta_path * min(norm3(to_carrot), d1_m) * _unit(to_carrot)


def _lateral(dv: Vec) -> Vec:
    """A horizontal unit vector to the right of ``dv`` (the escape side of an exactly head-on encounter)."""
    side = np.array([dv[1], -dv[0], 0.0])
    norm = norm3(side)
    return side / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


def repulsion_velocity(
    p: Vec,
    v: Vec,
    track_pos: Vec,
    track_vel: Vec,
    clearance_m: Vec,
    eta: float,
    d0_m: float,
    horizon_s: float,
) -> tuple[Vec, Vec]:
    """Velocity-aware repulsion of every track; returns the summed force and each track's ``rho`` (m).

    ``clearance_m``: per track, the distance its centre must keep from the vehicle's centre (track radius +
    vehicle radius + uncertainty). ``rho`` is the predicted surface distance at the closest approach of the
    constant-velocity relative motion within ``[0, horizon_s]``."""
    if track_pos.shape[0] == 0:
        return np.zeros(3), np.zeros(0)
    dp = p - track_pos
    dv = v - track_vel
    dv2 = np.einsum("ij,ij->i", dv, dv)
    t_c = np.clip(-np.einsum("ij,ij->i", dp, dv) / np.maximum(dv2, 1e-12), 0.0, horizon_s)
    miss = dp + dv * t_c[:, None]
    dist = row_norms(miss)
    rho = dist - clearance_m
    magnitude = eq24_magnitude(rho, eta, d0_m)
    force = np.zeros(3)
    for i in np.nonzero(magnitude > 0.0)[0]:
        direction = miss[i] / dist[i] if dist[i] > 1e-6 else _lateral(dv[i])
        force += magnitude[i] * direction
    return force, rho


def repulsion_position(p: Vec, track_pos: Vec, clearance_m: Vec, eta: float, d0_m: float) -> tuple[Vec, Vec]:
    """The paper's position-only repulsion (eqs. 24/25 per term): away from each track's centre now."""
    if track_pos.shape[0] == 0:
        return np.zeros(3), np.zeros(0)
    dp = p - track_pos
    dist = row_norms(dp)
    rho = dist - clearance_m
    magnitude = eq24_magnitude(rho, eta, d0_m)
    force = np.zeros(3)
    for i in np.nonzero(magnitude > 0.0)[0]:
        force += magnitude[i] * (dp[i] / dist[i] if dist[i] > 1e-6 else np.array([1.0, 0.0, 0.0]))
    return force, rho


def static_band(
    p: Vec, kinds: npt.NDArray[np.int64], params: Vec, r_safe_m: float, band_m: float, eta: float
) -> tuple[Vec, float]:
    """Repulsion of the nearest static obstacle, only within ``band_m`` of ``r_safe`` (eq. 24 with
    ``rho = d - (r_safe - band)`` and ``d0 = 2 band``); returns the force and the distance to that obstacle."""
    distance, qx, qy, qz = nearest_static(float(p[0]), float(p[1]), float(p[2]), kinds, params)
    if not math.isfinite(distance) or distance >= r_safe_m + band_m or distance <= 1e-9:
        return np.zeros(3), distance
    rho = np.array([distance - (r_safe_m - band_m)])
    magnitude = float(eq24_magnitude(rho, eta, 2.0 * band_m)[0])
    return magnitude * (p - np.array([qx, qy, qz])) / distance, distance


def blocking_tracks(
    guide: Guide,
    s_m: float,
    track_pos: Vec,
    track_vel: Vec,
    need_m: Vec,
    speed_mps: float,
    ahead_m: float,
    window_s: float,
    step_m: float = 0.5,
) -> tuple[npt.NDArray[np.int64], Vec]:
    """Tracks that sit on the path ahead when the vehicle gets there.

    The path ahead (``ahead_m``, sampled every ``step_m``) is reached at ``speed_mps``; a track blocks when, at
    one sample, its predicted centre is within ``need_m`` of the path point at the arrival time and also
    ``window_s`` before and after it (a crosser passes; a hovering or slow track stays). Returns the blocking
    tracks' indices and, for each, the predicted position at the first blocked arrival time."""
    if track_pos.shape[0] == 0 or s_m >= guide.length_m - 1e-6:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    s = s_m + np.arange(step_m, ahead_m + 1e-9, step_m)
    s = s[s <= guide.length_m]
    if s.size == 0:
        s = np.array([guide.length_m])
    points = guide.points_at(s)
    arrival = (s - s_m) / max(speed_mps, 1e-3)
    blocked = np.ones((s.size, track_pos.shape[0]), dtype=bool)
    for shift in (-window_s, 0.0, window_s):
        t = np.maximum(arrival + shift, 0.0)
        where = track_pos[None, :, :] + track_vel[None, :, :] * t[:, None, None]
        near = np.linalg.norm(where - points[:, None, :], axis=2) < need_m[None, :]
        blocked &= near
    hits = np.nonzero(np.any(blocked, axis=0))[0]
    first = np.argmax(blocked[:, hits], axis=0) if hits.size else np.zeros(0, dtype=np.int64)
    at = track_pos[hits] + track_vel[hits] * arrival[first][:, None]
    return hits.astype(np.int64), at
