"""Intercept placement: every moving obstacle is anchored to pass close to the nominal vehicle position at the
nominal time (``../shared/design/apf.md`` section (d)).

The nominal trajectory flies the global path at cruise speed from ``depart_s``. An anchor is an arc length
``s ~ U(0.15, 0.9) L``, a time ``t* = depart + s / v + N(0, 0.4 s)`` and a point ``P* = path(s) + e`` with a
random direction and ``|e| ~ |N(0, 0.2 m)|``; each motion kind is then solved for the parameters that put the
obstacle's centre at ``P*`` at ``t*``:

- ``circle``: the phase at ``t*`` follows from the seed alone, so the centre is ``P*`` less the radius vector;
- ``line``: the free path ``P* + v (t - t*)``, its start folded into the bounds (a reflected start with the
  velocity reversed gives the same bouncing motion);
- ``erratic``: the free displacement ``F(t*)`` follows from the seed, the start is ``P* - F(t*)`` shifted by
  whole bounce periods; a seed whose start would need a reflection is redrawn;
- ``waypoints``: a blocker that flies in, hovers at ``P*`` for its dwell, and leaves.

All functions return ``msf-scenario/1`` motion mappings (and the ``center`` for a circle).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.dynamic import CircleMotion, ErraticMotion, motion_states

__all__ = [
    "Anchor",
    "Nominal",
    "circle_through",
    "draw_anchor",
    "erratic_through",
    "hover_blocker",
    "line_through",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Nominal:
    """The global path flown at ``speed_mps`` from ``depart_s``."""

    path_enu_m: FloatArray
    speed_mps: float
    depart_s: float

    @property
    def arc_m(self) -> FloatArray:
        return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(self.path_enu_m, axis=0), axis=1))))

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1])

    @property
    def duration_s(self) -> float:
        return self.length_m / self.speed_mps

    def at_arc(self, s_m: FloatArray | float) -> FloatArray:
        """Points at arc lengths ``s_m`` (clipped to the path), ``(n, 3)``."""
        s = np.clip(np.atleast_1d(np.asarray(s_m, dtype=np.float64)), 0.0, self.length_m)
        arc = self.arc_m
        return np.stack([np.interp(s, arc, self.path_enu_m[:, axis]) for axis in range(3)], axis=1)

    def position(self, t_s: FloatArray | float) -> FloatArray:
        """Nominal positions at simulation times ``t_s`` (at the start before departure, at the goal after)."""
        return self.at_arc(self.speed_mps * (np.asarray(t_s, dtype=np.float64) - self.depart_s))

    def tangent(self, s_m: float) -> FloatArray:
        """Unit direction of the path at arc length ``s_m``."""
        arc = self.arc_m
        seg = int(np.clip(np.searchsorted(arc, s_m, side="right") - 1, 0, len(arc) - 2))
        d = self.path_enu_m[seg + 1] - self.path_enu_m[seg]
        return np.asarray(d / max(float(np.linalg.norm(d)), 1e-12))


@dataclass(frozen=True, kw_only=True)
class Anchor:
    """Where and when an obstacle meets the nominal trajectory."""

    arc_m: float
    t_s: float
    point_enu_m: FloatArray
    tangent: FloatArray


def draw_anchor(nominal: Nominal, rng: np.random.Generator, arc_m: float | None = None) -> Anchor:
    """An anchor per the module docstring (``arc_m`` fixes the arc length instead of drawing it)."""
    s = float(rng.uniform(0.15, 0.9) * nominal.length_m) if arc_m is None else arc_m
    t = nominal.depart_s + s / nominal.speed_mps + float(rng.normal(0.0, 0.4))
    direction = rng.normal(size=3)
    direction /= max(float(np.linalg.norm(direction)), 1e-12)
    point = nominal.at_arc(s)[0] + direction * abs(float(rng.normal(0.0, 0.2)))
    return Anchor(arc_m=s, t_s=max(t, nominal.depart_s), point_enu_m=point, tangent=nominal.tangent(s))


def circle_through(anchor: Anchor, radius_m: float, speed: tuple[float, float], seed: int) -> dict[str, Any]:
    """A circle motion (and its ``center``) whose obstacle is at the anchor point at the anchor time."""
    probe = CircleMotion(center_enu_m=(0.0, 0.0, 0.0), radius_m=radius_m, speed_range_mps=speed, seed=seed)
    offset = motion_states(probe, anchor.t_s)[0][0]
    center = anchor.point_enu_m - offset
    return {
        "center": [round(float(v), 4) for v in center],
        "motion": {"type": "circle", "radius_m": radius_m, "speed_mps": list(speed), "seed": seed},
    }


def _fold(x: float, v: float, low: float, high: float) -> tuple[float, float] | None:
    span = high - low
    if span <= 0.0:
        return None
    u = (x - low) % (2.0 * span)
    return (low + u, v) if u <= span else (low + 2.0 * span - u, -v)


def line_through(anchor: Anchor, velocity: FloatArray, low: FloatArray, high: FloatArray) -> dict[str, Any] | None:
    """A line motion at ``velocity`` through the anchor (clipped into the box ``[low, high]``, the bounds less the
    radius), its start folded into the box."""
    free = np.clip(anchor.point_enu_m, low, high) - velocity * anchor.t_s
    start, vel = [], []
    for axis in range(3):
        folded = _fold(float(free[axis]), float(velocity[axis]), float(low[axis]), float(high[axis]))
        if folded is None:
            return None
        start.append(round(folded[0], 6))
        vel.append(round(folded[1], 6))
    return {"motion": {"type": "line", "start": start, "velocity_mps": vel}}


def erratic_through(
    anchor: Anchor, params: dict[str, float], low: FloatArray, high: FloatArray, rng: np.random.Generator
) -> dict[str, Any] | None:
    """An erratic motion through the anchor: the first of 40 seeds whose start needs no reflection."""
    huge = (-1e9, -1e9, -1e9), (1e9, 1e9, 1e9)
    for _ in range(40):
        seed = int(rng.integers(0, 2**31 - 1))
        probe = ErraticMotion(
            start_enu_m=(0.0, 0.0, 0.0),
            speed_mps=params["speed_mps"],
            period_s=params["period_s"],
            turn_max_deg=params["turn_max_deg"],
            climb_mps=params["climb_mps"],
            seed=seed,
            box_min_enu_m=huge[0],
            box_max_enu_m=huge[1],
        )
        free = np.clip(anchor.point_enu_m, low, high) - motion_states(probe, anchor.t_s)[0][0]
        span = high - low
        u = np.mod(free - low, 2.0 * np.where(span > 0, span, 1.0))
        if np.all(u <= span):
            start = [round(float(v), 6) for v in low + u]
            return {"motion": {"type": "erratic", "start": start, **params, "seed": seed}}
    return None


def hover_blocker(
    point: FloatArray, approach: FloatArray, speed_mps: float, arrive_s: float, leave_s: float
) -> dict[str, Any]:
    """A waypoints blocker: from ``approach`` to ``point``, arriving there at ``arrive_s`` (or as soon as it can),
    hovering until ``leave_s``, then back to ``approach`` (and staying there)."""
    travel = float(np.linalg.norm(point - approach)) / speed_mps
    wait = max(arrive_s - travel, 0.0)
    dwell = max(leave_s - wait - travel, 0.0)
    return {
        "motion": {
            "type": "waypoints",
            "points": [[round(float(v), 4) for v in p] for p in (approach, point, approach)],
            "speed_mps": speed_mps,
            "dwell_s": [round(wait, 3), round(dwell, 3), 0.0],
            "loop": False,
        }
    }
