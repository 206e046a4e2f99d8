"""Motion of the moving obstacles of ``msf-scenario/1``: pure, vectorised position and velocity at any time.

Each motion kind of ``scenarios/README.md`` is a frozen dataclass here; ``motion_states(motion, t_s)`` gives the
centre position (ENU m) and velocity (ENU m/s) at an array of times (simulation time, s, >= 0). Obstacles never
react to the vehicle, so these are pure functions of the scenario and time. The simulator has its own
implementation (``sim/motion.py``); a test checks that the two agree for every kind.

- ``circle``: counter-clockwise about ``center`` from phase 0; speed redrawn once per second,
  ``speeds = default_rng(seed).uniform(low, high, n)``, ``speeds[k]`` during second ``[k, k + 1)``.
- ``line``: ``start + velocity * t``, each coordinate folded into the bounds shrunk by the radius (a specular
  bounce off every wall: the reflected coordinate of the free straight path).
- ``waypoints``: dwell ``dwell_s[i]`` at point ``i``, then a straight leg at ``speed_mps`` to point ``i + 1``;
  after the last point (and its dwell) back to point 0 and repeat when ``loop``, else stay at the last point.
- ``erratic``: horizontal speed ``v`` with heading ``theta`` (radians counter-clockwise from ENU x = east) and
  vertical speed ``w``, piecewise constant over periods ``[k T, (k + 1) T)``. With
  ``u = default_rng(seed).random(2 n + 1)``: ``theta_0 = 2 pi u[0]``; in period ``k`` the vertical speed is
  ``c (2 u[2k + 1] - 1)``; at the end of period ``k`` the heading turns by ``a (2 u[2k + 2] - 1)`` (``a`` =
  ``turn_max_deg`` in radians, ``c`` = ``climb_mps``). The free path is then folded into the shrunk bounds like
  ``line``. ``random`` draws are prefix-stable, so the motion does not depend on how far ahead it is evaluated.

Velocities are right-continuous: at a knot (a second boundary, a corner, a bounce) the velocity after it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "CircleMotion",
    "ErraticMotion",
    "LineMotion",
    "Motion",
    "WaypointsMotion",
    "max_speed_mps",
    "motion_states",
    "positions_enu_m",
    "velocities_enu_mps",
]

Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class CircleMotion:
    """Horizontal circle of ``radius_m`` about ``center_enu_m``; speed redrawn per second from ``speed_range_mps``."""

    center_enu_m: Vec3
    radius_m: float
    speed_range_mps: tuple[float, float]
    seed: int = 0


@dataclass(frozen=True, kw_only=True)
class LineMotion:
    """Constant velocity from ``start_enu_m``, bouncing inside ``[box_min_enu_m, box_max_enu_m]`` (the scenario
    bounds shrunk by the obstacle's radius, filled in by the scenario reader)."""

    start_enu_m: Vec3
    velocity_enu_mps: Vec3
    box_min_enu_m: Vec3
    box_max_enu_m: Vec3


@dataclass(frozen=True, kw_only=True)
class WaypointsMotion:
    """Straight legs between ``points_enu_m`` at ``speed_mps``, waiting ``dwell_s[i]`` at point ``i``."""

    points_enu_m: tuple[Vec3, ...]
    speed_mps: float
    dwell_s: tuple[float, ...]
    loop: bool = False


@dataclass(frozen=True, kw_only=True)
class ErraticMotion:
    """Seeded random walk of the heading (and the vertical speed) every ``period_s``, bouncing like ``LineMotion``."""

    start_enu_m: Vec3
    speed_mps: float
    period_s: float
    turn_max_deg: float
    climb_mps: float
    seed: int
    box_min_enu_m: Vec3
    box_max_enu_m: Vec3


Motion = CircleMotion | LineMotion | WaypointsMotion | ErraticMotion


def _times(t_s: npt.ArrayLike) -> FloatArray:
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    if t.ndim != 1:
        raise ValueError(f"t_s: must be a scalar or a 1-D array of times, got shape {t.shape}")
    if t.size and not (np.all(np.isfinite(t)) and float(t.min()) >= 0.0):
        raise ValueError("t_s: every time must be finite and >= 0")
    return t


def _fold(free: FloatArray, velocity: FloatArray, low: FloatArray, high: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Reflect free coordinates (``(n, 3)``) into ``[low, high]`` per axis; velocities flip on odd reflections."""
    span = high - low
    safe = np.where(span > 0.0, span, 1.0)
    u = np.mod(free - low, 2.0 * safe)
    back = u >= safe
    pos = np.where(span > 0.0, low + np.where(back, 2.0 * safe - u, u), low)
    vel = np.where(span > 0.0, np.where(back, -velocity, velocity), 0.0)
    return pos, vel


def _circle(m: CircleMotion, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    whole = np.floor(t).astype(np.int64)
    count = int(whole.max()) + 1 if t.size else 1
    speeds = np.random.default_rng(m.seed).uniform(m.speed_range_mps[0], m.speed_range_mps[1], size=count)
    cumulative = np.concatenate(([0.0], np.cumsum(speeds)))
    speed = speeds[whole]
    arc = cumulative[whole] + speed * (t - whole)
    cx, cy, cz = m.center_enu_m
    r = m.radius_m
    phase = arc / r if r > 0.0 else np.zeros_like(arc)
    cos, sin = np.cos(phase), np.sin(phase)
    pos = np.stack([cx + r * cos, cy + r * sin, np.full_like(t, cz)], axis=1)
    moving = speed if r > 0.0 else np.zeros_like(speed)
    vel = np.stack([-moving * sin, moving * cos, np.zeros_like(t)], axis=1)
    return pos, vel


def _line(m: LineMotion, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    v = np.asarray(m.velocity_enu_mps, dtype=np.float64)
    free = np.asarray(m.start_enu_m, dtype=np.float64) + t[:, None] * v
    low, high = np.asarray(m.box_min_enu_m), np.asarray(m.box_max_enu_m)
    return _fold(free, np.broadcast_to(v, free.shape), low, high)


def _waypoint_knots(m: WaypointsMotion) -> tuple[FloatArray, FloatArray]:
    """Times and positions of the piecewise-linear timeline of one pass (with the closing leg when looping)."""
    points = np.asarray(m.points_enu_m, dtype=np.float64).reshape(-1, 3)
    times, knots, now = [0.0], [points[0]], 0.0
    order = [*range(len(points)), 0] if m.loop else list(range(len(points)))
    for step, index in enumerate(order):
        if step > 0:
            now += float(np.linalg.norm(points[index] - knots[-1])) / m.speed_mps
            times.append(now)
            knots.append(points[index])
        if step < len(points):
            now += m.dwell_s[index]
            times.append(now)
            knots.append(points[index])
    return np.asarray(times), np.asarray(knots)


def _waypoints(m: WaypointsMotion, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    times, knots = _waypoint_knots(m)
    period = float(times[-1])
    local = np.mod(t, period) if m.loop and period > 0.0 else np.minimum(t, period)
    seg = np.clip(np.searchsorted(times, local, side="right") - 1, 0, len(times) - 2) if len(times) > 1 else None
    if seg is None:
        return np.broadcast_to(knots[0], (t.size, 3)).copy(), np.zeros((t.size, 3))
    dt = times[seg + 1] - times[seg]
    rate = np.where(dt[:, None] > 0.0, (knots[seg + 1] - knots[seg]) / np.where(dt > 0.0, dt, 1.0)[:, None], 0.0)
    pos = knots[seg] + rate * (local - times[seg])[:, None]
    ended = np.zeros(t.shape, dtype=bool) if m.loop else t >= period
    vel = np.where(ended[:, None], 0.0, rate)
    return pos, vel


def _erratic(m: ErraticMotion, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    period_index = np.floor(t / m.period_s).astype(np.int64)
    count = int(period_index.max()) + 1 if t.size else 1
    u = np.random.default_rng(m.seed).random(2 * count + 1)
    turns = math.radians(m.turn_max_deg) * (2.0 * u[2 : 2 * count + 1 : 2] - 1.0)  # turn at the end of period k
    heading = 2.0 * math.pi * u[0] + np.concatenate(([0.0], np.cumsum(turns[: count - 1])))
    climb = m.climb_mps * (2.0 * u[1 : 2 * count : 2] - 1.0)
    per_period = np.stack([m.speed_mps * np.cos(heading), m.speed_mps * np.sin(heading), climb], axis=1)
    corners = np.concatenate((np.zeros((1, 3)), np.cumsum(per_period * m.period_s, axis=0)))
    vel_free = per_period[period_index]
    free = np.asarray(m.start_enu_m) + corners[period_index] + vel_free * (t - period_index * m.period_s)[:, None]
    return _fold(free, vel_free, np.asarray(m.box_min_enu_m), np.asarray(m.box_max_enu_m))


def motion_states(motion: Motion, t_s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Centre positions (ENU m) and velocities (ENU m/s), each ``(n, 3)``, at the ``n`` times ``t_s`` (s, >= 0)."""
    t = _times(t_s)
    if isinstance(motion, CircleMotion):
        return _circle(motion, t)
    if isinstance(motion, LineMotion):
        return _line(motion, t)
    if isinstance(motion, WaypointsMotion):
        return _waypoints(motion, t)
    return _erratic(motion, t)


def positions_enu_m(motions: Sequence[Motion], t_s: npt.ArrayLike) -> FloatArray:
    """Positions of several obstacles at the same times: ``(n_times, n_obstacles, 3)``, ENU m."""
    t = _times(t_s)
    out = np.zeros((t.size, len(motions), 3))
    for k, motion in enumerate(motions):
        out[:, k, :] = motion_states(motion, t)[0]
    return out


def velocities_enu_mps(motions: Sequence[Motion], t_s: npt.ArrayLike) -> FloatArray:
    """Velocities of several obstacles at the same times: ``(n_times, n_obstacles, 3)``, ENU m/s."""
    t = _times(t_s)
    out = np.zeros((t.size, len(motions), 3))
    for k, motion in enumerate(motions):
        out[:, k, :] = motion_states(motion, t)[1]
    return out


def max_speed_mps(motion: Motion) -> float:
    """An upper bound of the obstacle's speed at any time (m/s): what a swept-volume check needs."""
    if isinstance(motion, CircleMotion):
        return motion.speed_range_mps[1] if motion.radius_m > 0.0 else 0.0
    if isinstance(motion, LineMotion):
        return float(np.linalg.norm(motion.velocity_enu_mps))
    if isinstance(motion, WaypointsMotion):
        return motion.speed_mps if len(motion.points_enu_m) > 1 else 0.0
    return math.hypot(motion.speed_mps, motion.climb_mps)
