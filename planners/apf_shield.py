"""The safety shield of the APF avoider: a short look-ahead check of the wanted velocity and a fan of
alternatives (PX4 Collision Prevention's guidance angle and ArduPilot BendyRuler's alternating probe, with its
keep-the-side hysteresis), see ``../shared/design/apf.md``.

Each candidate velocity is rolled out with the vehicle's limits (``apf_kernels``): against static obstacles and
the geofence it is flown for ``hold_s`` and then braked to rest (so that a stop stays possible), against the tracks
it is held for ``horizon_s`` while they move at constant velocity inside a tube that grows with the prediction
time (``track_grow``). The candidates are the fan around the wanted velocity (rotations, faster, slower, climb,
descend, stop) and an **escape set** independent of it: twelve courses around the wanted one at three speeds up
to the speed limit, level, and climbing and descending at the two slower ones (a sampled velocity obstacle: when
the wanted velocity is slow, a fan scaled from it holds no way out of a fast mover's path, and hovering is no
defence against one). The wanted velocity is kept when it is safe; otherwise the safe candidate nearest to it in
course and speed (preferring the side chosen last); if none is safe, the static-safe one with the largest dynamic
margin, else the largest static margin. The last tick's escape (``previous``) is a candidate too, preferred while
it stays safe or nearly the best (commitment: no flip-flop between escapes). The dynamic margins of all
candidates are computed first (cheap); the static rollouts (the costly part in clutter) only for the candidates in
the order they would be chosen, until one passes.
Pure: arrays in, arrays out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.apf_field import norm3
from planners.apf_follow import follow_margins as _follow_margins
from planners.apf_kernels import dynamic_margins as _dynamic_margins
from planners.apf_kernels import rollout_margins
from planners.apf_kernels import static_margins as _static_margins
from planners.apf_kernels import violation_times as _violation_times

__all__ = ["ShieldChoice", "ShieldLimits", "candidates", "shield"]

dynamic_margins: Any = _dynamic_margins  # numba dispatchers (called with unpacked argument tuples)
static_margins: Any = _static_margins
violation_times: Any = _violation_times
follow_margins: Any = _follow_margins

Vec = npt.NDArray[np.float64]

_ANGLES_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 135.0, -135.0, 180.0)


@dataclass(frozen=True, kw_only=True)
class ShieldLimits:
    """Limits the rollouts fly with (already reduced by the avoider's margins) and what they must keep."""

    max_speed_mps: float
    max_accel_mps2: float
    yaw_rate_rad_s: float
    pitch_slope: float
    static_need_m: float
    fence_side_m: float
    fence_top_m: float
    fence_floor_m: float
    dt_s: float
    hold_s: float
    horizon_s: float
    lag_s: float = 0.0  # the static rollouts count a step closing on a solid at c m/s this times c nearer
    grow_cap_s: float = math.inf  # the tracks' tubes grow only this long (planners.apf_reach)
    latest_violation: bool = False  # nothing safe: the candidate that enters a tube latest (else: largest margin)

    def limits_array(self) -> Vec:
        return np.array(
            [
                self.max_speed_mps,
                self.max_accel_mps2,
                self.yaw_rate_rad_s,
                self.pitch_slope if math.isfinite(self.pitch_slope) else 1e9,
                self.static_need_m,
                self.fence_side_m,
                self.fence_top_m,
                self.fence_floor_m,
            ]
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class ShieldChoice:
    velocity_enu_mps: Vec
    index: int  # 0: the wanted velocity was kept
    side: int  # +1 left (counter-clockwise), -1 right, 0 straight
    margins: Vec  # (K, 2) static and dynamic margins of every candidate


_COS = np.cos(np.radians(_ANGLES_DEG))
_SIN = np.sin(np.radians(_ANGLES_DEG))
_ROTATION_COSTS = np.abs(np.radians(_ANGLES_DEG))
_ROTATION_SIDES = np.where(np.abs(_ANGLES_DEG) < 180.0, np.sign(_ANGLES_DEG), 0.0).astype(np.int64)
_EXTRA_COSTS = np.array([0.4, 0.3, 0.6, 0.6, 2.5])

_ESCAPE_COURSES_DEG = np.arange(-150.0, 180.0 + 1e-9, 30.0)
# (fraction of the speed limit, fraction of the climb slope): level at three speeds, climbing and descending at
# the two slower ones (84 escapes: their rollouts against every near track are the shield's main cost)
_ESCAPE_RINGS = ((0.45, 0.0), (0.75, 0.0), (1.0, 0.0), (0.45, 0.8), (0.45, -0.8), (0.75, 0.8), (0.75, -0.8))
_ESCAPE_BASE_COST = 0.5
_ESCAPE_SPEED_COST = 0.15  # per m/s away from the wanted speed
_ESCAPE_CLIMB_COST = 0.3
_FALLBACK_STATIC_TRIES = 12
_KEEP_COST = 0.2  # the last tick's escape: preferred to any other alternative while safe ...
_KEEP_SLACK_M = 0.1  # ... and, when none is safe, while its margin is within this of the best

_REL = np.radians(np.tile(_ESCAPE_COURSES_DEG, len(_ESCAPE_RINGS)))
_RING_SPEED = np.repeat([r[0] for r in _ESCAPE_RINGS], len(_ESCAPE_COURSES_DEG))
_RING_CLIMB = np.repeat([r[1] for r in _ESCAPE_RINGS], len(_ESCAPE_COURSES_DEG))
_REL_COS, _REL_SIN = np.cos(_REL), np.sin(_REL)
_ESCAPE_SIDES = np.where(np.abs(_REL) < math.pi - 1e-9, np.sign(_REL), 0.0).astype(np.int64)
_ESCAPE_FIXED_COSTS = _ESCAPE_BASE_COST + np.abs(_REL) + _ESCAPE_CLIMB_COST * (_RING_CLIMB != 0.0)


def candidates(v_want: Vec, max_speed_mps: float, pitch_slope: float) -> tuple[Vec, Vec, npt.NDArray[np.int64]]:
    """The fan around ``v_want``: rotations about the vertical, faster and slower, climbing and descending, stop.

    Returns the candidate velocities (K, 3), their preference costs (K,) and their sides (K,)."""
    hx, hy, vz = float(v_want[0]), float(v_want[1]), float(v_want[2])
    n = len(_ANGLES_DEG)
    rows = np.empty((n + 5, 3))
    rows[:n, 0] = _COS * hx - _SIN * hy
    rows[:n, 1] = _SIN * hx + _COS * hy
    rows[:n, 2] = vz
    speed = norm3(v_want)
    rows[n] = v_want * (min(1.5, max_speed_mps / speed) if speed > 1e-6 else 0.0)
    rows[n + 1] = 0.5 * v_want
    climb = 0.8 * pitch_slope * math.hypot(hx, hy) if math.isfinite(pitch_slope) else 0.0
    rows[n + 2] = (hx, hy, climb)
    rows[n + 3] = (hx, hy, -climb)
    rows[n + 4] = 0.0
    costs = np.concatenate((_ROTATION_COSTS, _EXTRA_COSTS))
    sides = np.concatenate((_ROTATION_SIDES, np.zeros(5, dtype=np.int64)))
    return rows, costs, sides


def _escape_set(
    v_want: Vec, v_prev: Vec, max_speed_mps: float, pitch_slope: float
) -> tuple[Vec, Vec, npt.NDArray[np.int64]]:
    """Courses every 30 deg around the wanted course (the current one when the wanted velocity is nearly zero),
    at the rings' speeds and climbs; their costs and sides."""
    ref = v_want if math.hypot(float(v_want[0]), float(v_want[1])) > 0.05 else v_prev
    hx, hy = float(ref[0]), float(ref[1])
    norm = math.hypot(hx, hy)
    cx, cy = (hx / norm, hy / norm) if norm > 1e-6 else (1.0, 0.0)
    speed = _RING_SPEED * max_speed_mps
    rows = np.empty((len(_REL), 3))
    rows[:, 0] = speed * (_REL_COS * cx - _REL_SIN * cy)
    rows[:, 1] = speed * (_REL_SIN * cx + _REL_COS * cy)
    rows[:, 2] = speed * _RING_CLIMB * (pitch_slope if math.isfinite(pitch_slope) else 0.0)
    costs = _ESCAPE_FIXED_COSTS + _ESCAPE_SPEED_COST * np.abs(
        np.sqrt(np.einsum("ij,ij->i", rows, rows)) - norm3(v_want)
    )
    return rows, costs, _ESCAPE_SIDES


def shield(
    p: Vec,
    v_prev: Vec,
    v_want: Vec,
    track_pos: Vec,
    track_vel: Vec,
    track_need: Vec,
    track_grow: Vec,
    kinds: npt.NDArray[np.int64],
    params: Vec,
    lower: Vec,
    upper: Vec,
    limits: ShieldLimits,
    *,
    check_static: bool,
    check_dynamic: bool,
    prefer_side: int,
    previous: Vec | None = None,
    path: tuple[Vec, Vec, Vec, Vec] | None = None,
) -> ShieldChoice:
    """Keep ``v_want`` if its rollout is safe, else the best alternative (see the module docstring).

    ``path`` = (vertices, tangents, arc lengths, follow) of the global path (``planners.apf_follow``): a candidate
    whose straight stop fails the static check is rolled out again braking along the path, and the larger margin
    counts (following a path that bends round a wall is not unsafe because a straight stop would not be)."""
    cands, costs, sides = candidates(v_want, limits.max_speed_mps, limits.pitch_slope)
    if not (check_static or check_dynamic):
        return ShieldChoice(velocity_enu_mps=v_want, index=0, side=0, margins=np.full((len(cands), 2), np.inf))
    if not check_dynamic:
        track_pos = np.zeros((0, 3))
        track_vel = track_need = track_grow = np.zeros(0)
    kinds_used = kinds if check_static else np.zeros(0, dtype=np.int64)
    arrays = (
        np.ascontiguousarray(p, dtype=np.float64),
        np.ascontiguousarray(v_prev, dtype=np.float64),
    )
    rest: tuple[Any, ...] = (
        limits.limits_array(),
        kinds_used,
        np.ascontiguousarray(params, dtype=np.float64).reshape(-1, 6),
        np.ascontiguousarray(lower, dtype=np.float64),
        np.ascontiguousarray(upper, dtype=np.float64),
        np.ascontiguousarray(track_pos, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(track_vel, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(track_need, dtype=np.float64),
        np.ascontiguousarray(track_grow, dtype=np.float64),
        np.array([limits.dt_s, limits.hold_s, limits.horizon_s, limits.lag_s, limits.grow_cap_s]),
    )
    lim, timing = rest[0], rest[9]

    def stat_of(rows: Vec, straight: Vec | None = None) -> Vec:
        out = static_margins(*arrays, rows, lim, *rest[1:5], timing) if straight is None else straight.copy()
        bad = np.nonzero(out < 0.0)[0]
        if path is not None and bad.size and rest[1].size:
            again = follow_margins(*arrays, np.ascontiguousarray(rows[bad]), lim, *rest[1:5], timing, *path)
            out[bad] = np.maximum(out[bad], again)
        return np.asarray(out)

    first = rollout_margins(*arrays, cands[:1], *rest)  # the wanted velocity alone first: usually it is safe
    if not check_static:
        first[:, 0] = np.inf
    elif first[0, 0] < 0.0:
        first[:, 0] = stat_of(cands[:1], first[:, 0])
    if first[0, 0] >= 0.0 and first[0, 1] >= 0.0:
        margins = np.full((len(cands), 2), np.nan)
        margins[0] = first[0]
        return ShieldChoice(velocity_enu_mps=v_want, index=0, side=0, margins=margins)
    n_fan = len(cands)
    esc, esc_costs, esc_sides = _escape_set(v_want, v_prev, limits.max_speed_mps, limits.pitch_slope)
    cands = np.ascontiguousarray(np.vstack((cands, esc)))
    costs, sides = np.concatenate((costs, esc_costs)), np.concatenate((sides, esc_sides))
    keep = -1
    if previous is not None and norm3(previous) > 1e-6:
        # the escape chosen last tick, kept while it stays safe (or nearly the best): an escape re-chosen from
        # scratch every tick flips between courses, and the vehicle, limited in acceleration and course rate,
        # never gets going in any of them
        keep = len(cands)
        cross = float(v_want[0] * previous[1] - v_want[1] * previous[0])
        cands = np.ascontiguousarray(np.vstack((cands, previous)))
        costs = np.concatenate((costs, [_KEEP_COST]))
        sides = np.concatenate((sides, [int(np.sign(cross))])).astype(np.int64)
    dyn = dynamic_margins(*arrays, cands, lim, *rest[5:9], timing)
    dyn[0] = first[0, 1]
    stat = np.full(len(cands), np.nan)
    stat[0] = first[0, 0]

    def static_ok(k: int) -> bool:
        if not check_static:
            stat[k] = np.inf
        elif math.isnan(stat[k]):
            stat[k] = stat_of(cands[k : k + 1])[0]
        return bool(stat[k] >= 0.0)

    penalty = np.where((prefer_side != 0) & (sides == -prefer_side), 0.4, 0.0)
    safe_dyn = np.nonzero(dyn >= 0.0)[0]
    for k in safe_dyn[np.argsort(costs[safe_dyn] + penalty[safe_dyn], kind="stable")].tolist():
        if static_ok(k):
            return _choice(cands, k, sides, stat, dyn)
    # nothing safe: the static-safe candidate with the largest dynamic margin (tried in that order; with
    # ``latest_violation``, the one whose rollout enters a tube latest, then the largest margin) ...
    order = np.argsort(-dyn, kind="stable")
    late = None
    if limits.latest_violation and rest[5].shape[0]:
        late = violation_times(*arrays, cands, lim, *rest[5:9], timing)
        order = np.lexsort((-dyn, -late))
    for k in order[:_FALLBACK_STATIC_TRIES].tolist():
        if static_ok(k):
            if late is not None:
                as_good = keep >= 0 and late[keep] >= late[k] - 1e-9 and dyn[keep] >= dyn[k] - _KEEP_SLACK_M
            else:
                as_good = keep >= 0 and dyn[keep] >= dyn[k] - _KEEP_SLACK_M
            if keep >= 0 and k != keep and as_good and static_ok(keep):
                k = keep
            return _choice(cands, k, sides, stat, dyn)
    # ... else the largest static margin (among the fan and those already rolled out: a static rollout of every
    # escape would cost a millisecond in clutter)
    missing = np.nonzero(np.isnan(stat[:n_fan]))[0]
    if missing.size:
        stat[missing] = stat_of(np.ascontiguousarray(cands[missing]))
    k = int(np.argmax(np.where(np.isnan(stat), -np.inf, stat)))
    if stat[k] >= 0.0:  # static-safe ones beyond the first tries: the largest dynamic margin among them
        ok = np.nonzero(np.where(np.isnan(stat), False, stat >= 0.0))[0]
        k = int(ok[np.argmax(dyn[ok])])
    return _choice(cands, k, sides, stat, dyn)


def _choice(cands: Vec, k: int, sides: npt.NDArray[np.int64], stat: Vec, dyn: Vec) -> ShieldChoice:
    return ShieldChoice(
        velocity_enu_mps=cands[k].copy(), index=k, side=int(sides[k]), margins=np.stack((stat, dyn), axis=1)
    )
