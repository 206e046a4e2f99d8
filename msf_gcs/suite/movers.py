"""The moving obstacles of each tier, every one anchored on the nominal trajectory (``placement``).

Each factory returns candidate obstacles (``msf-scenario/1`` mappings with ``radius_m``, without ``id``); the
episode builder checks each against the start and goal and redraws it when it comes too close. Radii are 0.5 m in
T0-T2, drawn from {0.3, 0.5, 1.0} m in T3-T5 and 1 m for the T6 blockers; in T1, T3-T5 a fifth of the movers
climb or descend at up to 0.5 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from msf_gcs.suite.placement import (
    Anchor,
    Nominal,
    circle_through,
    draw_anchor,
    erratic_through,
    hover_blocker,
    line_through,
)

__all__ = ["MOVERS", "RADII_M", "MoverFactory"]

RADII_M = (0.3, 0.5, 1.0)
Box = tuple[np.ndarray, np.ndarray]
# (nominal, rng, bounds (low, high), hints) -> one candidate (a convoy: several), or None when it cannot be placed.
# hints: "arcs" (arc lengths to anchor at, e.g. cluttered ones; empty: anywhere), "door" (T6: the window centre)
MoverFactory = Callable[[Nominal, np.random.Generator, Box, dict[str, np.ndarray]], list[dict[str, Any]] | None]


def _shrunk(bounds: Box, radius: float) -> Box:
    return bounds[0] + radius, bounds[1] - radius


def _horizontal(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit horizontal tangent and its left normal (x east, y north)."""
    h = np.array([direction[0], direction[1], 0.0])
    norm = float(np.linalg.norm(h))
    h = h / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    return h, np.array([-h[1], h[0], 0.0])


def _climb(rng: np.random.Generator) -> float:
    return float(rng.uniform(-0.5, 0.5)) if rng.random() < 0.2 else 0.0


def _anchor(nominal: Nominal, rng: np.random.Generator, hints: dict[str, np.ndarray]) -> Anchor:
    arcs = hints.get("arcs", np.zeros(0))
    if arcs.size:
        return draw_anchor(nominal, rng, arc_m=float(rng.choice(arcs)))
    return draw_anchor(nominal, rng)


def _crossing_line(
    anchor: Anchor, rng: np.random.Generator, bounds: Box, radius: float, speed: float, angle_deg: float
) -> dict[str, Any] | None:
    tangent, normal = _horizontal(anchor.tangent)
    angle = math.radians(angle_deg) * (1.0 if rng.random() < 0.5 else -1.0)
    velocity = speed * (math.cos(angle) * tangent + math.sin(angle) * normal)
    velocity[2] = _climb(rng)
    low, high = _shrunk(bounds, radius)
    return line_through(anchor, velocity, low, high)


def _erratic(
    anchor: Anchor, rng: np.random.Generator, bounds: Box, radius: float, speed: float
) -> dict[str, Any] | None:
    period = round(float(rng.uniform(0.5, 1.5)), 3)
    params = {
        "speed_mps": round(speed, 3),
        "period_s": period,
        "turn_max_deg": round(min(180.0, 90.0 * period), 3),  # at most 90 deg/s on average
        "climb_mps": round(float(rng.uniform(0.1, 0.5)), 3) if rng.random() < 0.2 else 0.0,
    }
    low, high = _shrunk(bounds, radius)
    return erratic_through(anchor, params, low, high, rng)


def paper_circles(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T0: a sphere of 0.5 m on a 3 m circle, speed U(0, 1) redrawn each second (the paper's movers)."""
    mover = circle_through(_anchor(nominal, rng, hints), 3.0, (0.0, 1.0), int(rng.integers(0, 2**31 - 1)))
    return [{"radius_m": 0.5, **mover}]


def crosser(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T1: a line crossing the path at 30-150 deg, 0.5-1.5 m/s."""
    speed, angle = float(rng.uniform(0.5, 1.5)), float(rng.uniform(30.0, 150.0))
    mover = _crossing_line(_anchor(nominal, rng, hints), rng, bounds, 0.5, speed, angle)
    return None if mover is None else [{"radius_m": 0.5, **mover}]


def head_on(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T2: along the path, against the vehicle at 0.5-2 m/s, or ahead of it at 0.5-1.5 m/s (overtaken)."""
    anchor = _anchor(nominal, rng, hints)
    tangent, _ = _horizontal(anchor.tangent)
    head_on = rng.random() < 0.5
    velocity = (-float(rng.uniform(0.5, 2.0)) if head_on else float(rng.uniform(0.5, 1.5))) * tangent
    mover = line_through(anchor, velocity, *_shrunk(bounds, 0.5))
    return None if mover is None else [{"radius_m": 0.5, **mover}]


def dense_mixed(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T3: a circle, a line or an erratic mover at 0.2-2 m/s."""
    radius = float(rng.choice(RADII_M))
    anchor = _anchor(nominal, rng, hints)
    kind = int(rng.integers(3))
    mover: dict[str, Any] | None
    if kind == 0:
        low = float(rng.uniform(0.2, 1.0))
        speed = (round(low, 3), round(min(2.0, low + float(rng.uniform(0.2, 1.0))), 3))
        mover = circle_through(anchor, round(float(rng.uniform(1.5, 4.0)), 3), speed, int(rng.integers(0, 2**31 - 1)))
    elif kind == 1:
        angle = float(rng.uniform(0.0, 180.0))
        mover = _crossing_line(anchor, rng, bounds, radius, float(rng.uniform(0.2, 2.0)), angle)
    else:
        mover = _erratic(anchor, rng, bounds, radius, float(rng.uniform(0.2, 2.0)))
    return None if mover is None else [{"radius_m": radius, **mover}]


def fast_erratic(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T4 and T5: an erratic mover at 1-3 m/s (0.5-1.5 x cruise), turning at most 90 deg/s."""
    radius = float(rng.choice(RADII_M))
    mover = _erratic(_anchor(nominal, rng, hints), rng, bounds, radius, float(rng.uniform(1.0, 3.0)))
    return None if mover is None else [{"radius_m": radius, **mover}]


def blocker(
    nominal: Nominal, rng: np.random.Generator, bounds: Box, hints: dict[str, np.ndarray]
) -> list[dict[str, Any]] | None:
    """T6: at the centre of the window the path goes through (hints: its arc length and centre) either a
    waypoints mover hovering there from before departure until 5-20 s after the vehicle's nominal arrival, or a
    slow convoy of 3-5 movers (0.2-0.5 m/s, 2.5-3 m apart) through the window against the vehicle, occupying it
    from before departure on. Radius 1 m: no position in the 2.4 m window keeps r_safe from a sphere at its
    centre, and the nominal path (within 0.7 m of the centre in each axis) runs into it."""
    s = float(hints["arcs"][0])
    door = np.asarray(hints["door"], dtype=np.float64)
    t_arrive = nominal.depart_s + s / nominal.speed_mps
    tangent, _ = _horizontal(nominal.tangent(s))
    if rng.random() < 0.5:
        approach = door + tangent * float(rng.uniform(4.0, 8.0))
        speed = round(float(rng.uniform(0.5, 1.5)), 3)
        arrive = nominal.depart_s - float(rng.uniform(0.5, 2.0))
        leave = t_arrive + float(rng.uniform(5.0, 20.0))
        return [{"radius_m": 1.0, **hover_blocker(door, approach, speed, arrive, leave)}]
    speed, spacing = float(rng.uniform(0.2, 0.5)), float(rng.uniform(2.5, 3.0))
    count = int(rng.integers(3, 6))
    out = []
    for j in range(-(count - 2), 2):
        place = Anchor(arc_m=s, t_s=t_arrive, point_enu_m=door + tangent * spacing * j, tangent=tangent)
        mover = line_through(place, -speed * tangent, *_shrunk(bounds, 1.0))
        if mover is None:
            return None
        out.append({"radius_m": 1.0, **mover})
    return out


# tier key -> (mover factory, (fewest, most) movers)
MOVERS: dict[str, tuple[MoverFactory, tuple[int, int]]] = {
    "T0": (paper_circles, (2, 2)),
    "T1": (crosser, (4, 8)),
    "T2": (head_on, (2, 4)),
    "T3": (dense_mixed, (10, 20)),
    "T4": (fast_erratic, (6, 12)),
    "T5": (fast_erratic, (6, 12)),
    "T6": (blocker, (1, 1)),
}
