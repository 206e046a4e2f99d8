"""The simulator's own motion model of moving obstacles (``scenarios/README.md``), independent of ``planners``.

Scalar and incremental on purpose (tables extended on demand, explicit walks over legs and periods), so that it
shares no code, and no vectorisation bug, with ``planners.dynamic``; a test checks that both agree.

Definitions (ENU metres, simulation time in s; velocities right-continuous at knots):

- ``circle``: ``speeds = default_rng(seed).uniform(low, high, n)``, ``speeds[k]`` in second ``[k, k + 1)``; arc
  ``s(t)``, phase ``s / radius`` counter-clockwise from ``center + [radius, 0, 0]``.
- ``line``: the free path ``start + velocity t``, each coordinate reflected into ``[lo, hi]`` (the bounds shrunk
  by the radius): with ``L = hi - lo`` and ``u = (x - lo) mod 2L``, the coordinate is ``lo + u`` for ``u < L``,
  else ``lo + 2L - u`` (velocity reversed).
- ``waypoints``: dwell at point 0, leg to point 1, dwell, ...; with ``loop`` a closing leg back to point 0 and the
  whole cycle repeats; otherwise it stays at the last point.
- ``erratic``: ``u = default_rng(seed).random(...)``; heading (rad, counter-clockwise from east)
  ``2 pi u[0]``; period ``k`` has vertical speed ``c (2 u[2k + 1] - 1)`` and ends with a heading turn
  ``a (2 u[2k + 2] - 1)``; the free piecewise-linear path is reflected like ``line``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MotionModel", "SimCircle", "SimErratic", "SimLine", "SimMotion", "SimWaypoints", "motion_model"]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class SimCircle:
    center_enu_m: Vec3
    radius_m: float
    speed_low_mps: float
    speed_high_mps: float
    seed: int


@dataclass(frozen=True, kw_only=True)
class SimLine:
    start_enu_m: Vec3
    velocity_enu_mps: Vec3
    low_enu_m: Vec3  # the bounds shrunk by the obstacle's radius
    high_enu_m: Vec3


@dataclass(frozen=True, kw_only=True)
class SimWaypoints:
    points_enu_m: tuple[Vec3, ...]
    speed_mps: float
    dwell_s: tuple[float, ...]
    loop: bool


@dataclass(frozen=True, kw_only=True)
class SimErratic:
    start_enu_m: Vec3
    speed_mps: float
    period_s: float
    turn_max_deg: float
    climb_mps: float
    seed: int
    low_enu_m: Vec3
    high_enu_m: Vec3


SimMotion = SimCircle | SimLine | SimWaypoints | SimErratic


def _reflect(x: float, v: float, lo: float, hi: float) -> tuple[float, float]:
    span = hi - lo
    if span <= 0.0:
        return lo, 0.0
    u = math.fmod(x - lo, 2.0 * span)
    if u < 0.0:
        u += 2.0 * span
    if u < span:
        return lo + u, v
    return lo + 2.0 * span - u, -v


class MotionModel:
    """Position and velocity of one obstacle at any time >= 0 (``state(t_s)``)."""

    def __init__(self, motion: SimMotion) -> None:
        self.motion = motion
        self._table: list[float] = []  # circle: cumulative arc per second; erratic: the uniform draws
        self._speeds: list[float] = []  # circle: speed per second
        self._corners: list[Vec3] = []  # erratic: free position at the start of each period
        self._velocities: list[Vec3] = []  # erratic: free velocity per period
        self._legs: list[tuple[float, float, Vec3, Vec3]] = []  # waypoints: (t0, t1, p0, p1) of one pass
        self._starts: list[float] = []
        self._period_s = 0.0
        if isinstance(motion, SimWaypoints):
            self._build_legs(motion)

    # -- circle ---------------------------------------------------------------------------------------------

    def arc_m(self, t_s: float) -> float:
        """Circle only: the arc length travelled by ``t_s``."""
        m = self.motion
        if not isinstance(m, SimCircle):
            raise ValueError(f"arc_m: only a circle motion has an arc length, not {type(m).__name__}")
        whole = math.floor(t_s)
        if len(self._table) <= whole + 1:
            size = max(64, 2 * whole + 2)
            speeds = np.random.default_rng(m.seed).uniform(m.speed_low_mps, m.speed_high_mps, size=size)
            self._table = [0.0]
            for speed in speeds:
                self._table.append(self._table[-1] + float(speed))
            self._speeds = [float(s) for s in speeds]
        return self._table[whole] + self._speeds[whole] * (t_s - whole)

    def _circle_state(self, m: SimCircle, t_s: float) -> tuple[Vec3, Vec3]:
        arc = self.arc_m(t_s)
        speed = self._speeds[math.floor(t_s)]
        cx, cy, cz = m.center_enu_m
        if m.radius_m <= 0.0:
            return (cx, cy, cz), (0.0, 0.0, 0.0)
        phase = arc / m.radius_m
        c, s = math.cos(phase), math.sin(phase)
        return (cx + m.radius_m * c, cy + m.radius_m * s, cz), (-speed * s, speed * c, 0.0)

    # -- line and erratic -----------------------------------------------------------------------------------

    @staticmethod
    def _bounce(free: Vec3, vel: Vec3, low: Vec3, high: Vec3) -> tuple[Vec3, Vec3]:
        axes = [_reflect(free[i], vel[i], low[i], high[i]) for i in range(3)]
        return (axes[0][0], axes[1][0], axes[2][0]), (axes[0][1], axes[1][1], axes[2][1])

    def _erratic_extend(self, m: SimErratic, periods: int) -> None:
        if len(self._corners) > periods:
            return
        count = max(64, 2 * periods + 2)
        self._table = [float(u) for u in np.random.default_rng(m.seed).random(2 * count + 1)]
        self._corners, self._velocities = [m.start_enu_m], []
        heading = 2.0 * math.pi * self._table[0]
        turn_max = math.radians(m.turn_max_deg)
        for k in range(count):
            climb = m.climb_mps * (2.0 * self._table[2 * k + 1] - 1.0)
            vel = (m.speed_mps * math.cos(heading), m.speed_mps * math.sin(heading), climb)
            x, y, z = self._corners[-1]
            self._velocities.append(vel)
            self._corners.append((x + vel[0] * m.period_s, y + vel[1] * m.period_s, z + vel[2] * m.period_s))
            heading += turn_max * (2.0 * self._table[2 * k + 2] - 1.0)

    def _erratic_state(self, m: SimErratic, t_s: float) -> tuple[Vec3, Vec3]:
        k = math.floor(t_s / m.period_s)
        self._erratic_extend(m, k + 1)
        x, y, z = self._corners[k]
        vel = self._velocities[k]
        dt = t_s - k * m.period_s
        return self._bounce((x + vel[0] * dt, y + vel[1] * dt, z + vel[2] * dt), vel, m.low_enu_m, m.high_enu_m)

    # -- waypoints ------------------------------------------------------------------------------------------

    def _build_legs(self, m: SimWaypoints) -> None:
        now = 0.0
        count = len(m.points_enu_m)
        for i, point in enumerate(m.points_enu_m):
            self._legs.append((now, now + m.dwell_s[i], point, point))
            now += m.dwell_s[i]
            if i + 1 < count or (m.loop and count > 1):
                target = m.points_enu_m[(i + 1) % count]
                duration = math.dist(point, target) / m.speed_mps
                self._legs.append((now, now + duration, point, target))
                now += duration
        self._starts = [leg[0] for leg in self._legs]
        self._period_s = now

    def _waypoints_state(self, m: SimWaypoints, t_s: float) -> tuple[Vec3, Vec3]:
        if self._period_s <= 0.0 or (not m.loop and t_s >= self._period_s):
            return m.points_enu_m[-1] if not m.loop else m.points_enu_m[0], (0.0, 0.0, 0.0)
        local = math.fmod(t_s, self._period_s) if m.loop else t_s
        index = bisect.bisect_right(self._starts, local) - 1
        t0, t1, p0, p1 = self._legs[index]
        if t1 <= t0:
            return p1, (0.0, 0.0, 0.0)
        f = (local - t0) / (t1 - t0)
        pos = (p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]), p0[2] + f * (p1[2] - p0[2]))
        rate = 1.0 / (t1 - t0)
        return pos, ((p1[0] - p0[0]) * rate, (p1[1] - p0[1]) * rate, (p1[2] - p0[2]) * rate)

    # -- dispatch -------------------------------------------------------------------------------------------

    def state(self, t_s: float) -> tuple[Vec3, Vec3]:
        """Centre position (ENU m) and velocity (ENU m/s) at ``t_s`` >= 0."""
        if not math.isfinite(t_s) or t_s < 0.0:
            raise ValueError(f"t_s: must be a finite time >= 0, got {t_s!r}")
        m = self.motion
        if isinstance(m, SimCircle):
            return self._circle_state(m, t_s)
        if isinstance(m, SimLine):
            free = tuple(m.start_enu_m[i] + m.velocity_enu_mps[i] * t_s for i in range(3))
            return self._bounce((free[0], free[1], free[2]), m.velocity_enu_mps, m.low_enu_m, m.high_enu_m)
        if isinstance(m, SimWaypoints):
            return self._waypoints_state(m, t_s)
        return self._erratic_state(m, t_s)


def motion_model(motion: SimMotion) -> MotionModel:
    """A fresh model of ``motion`` (it caches tables, so keep one per obstacle)."""
    return MotionModel(motion)
