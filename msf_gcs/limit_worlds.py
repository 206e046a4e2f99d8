"""Limit-bound synthetic worlds (``msf-scenario/1`` dicts): scenarios whose free space admits a path only with
the vehicle's pitch and turn limits planned for, not added afterwards.

- ``wall_climb``: a full-width wall a few metres in front of the start, too close to climb over in a straight
  line under the pitch limit (issue 11's example: 16 m high, 5 m ahead, 35 deg pitch, 90 deg turns);
- ``vertical_shaft``: a slab across the whole map with one square shaft through it, the goal above it;
- ``hairpin``: two parallel corridors joined at one end, start and goal at the closed end: a 180 deg turnaround;
- ``slalom``: full-height walls across the map with their openings at alternate ends;
- ``limit_battery``: many variants of each, with tight pitch (15-35 deg) and turn (30-90 deg) limits and
  seeded jitter of start and goal. Under 30 deg the grid's moves cannot turn at all (their smallest horizontal
  turn is 45 deg), so those cases test that a plan is ``exact`` only when its smoothing brings it within the
  limit, and honest otherwise.

Each builder is deterministic for its arguments.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from msf_gcs.worlds import _scenario

__all__ = ["hairpin", "limit_battery", "slalom", "vertical_shaft", "wall_climb"]


def _box(low: list[float], high: list[float]) -> dict[str, Any]:
    return {"type": "box", "min": low, "max": high}


def _jitter(point: list[float], rng: np.random.Generator | None, amount: float = 0.3) -> list[float]:
    if rng is None:
        return point
    return [round(v + float(rng.uniform(-amount, amount)), 3) for v in point]


def _limits(pitch_deg: float, turn_deg: float) -> dict[str, float]:
    return {"max_pitch_deg": pitch_deg, "max_turn_deg": turn_deg}


def wall_climb(
    *,
    pitch_deg: float = 35.0,
    turn_deg: float = 90.0,
    height_m: float = 16.0,
    gap_m: float = 5.0,
    seed: int | None = None,
    resolution_m: float = 1.0,
) -> dict[str, Any]:
    """A 20 x 20 x 20 m map with a 1 m thick wall across its whole width, ``gap_m`` in front of the start
    (at 2 m) and ``height_m`` high; the goal is behind it at 3 m."""
    rng = None if seed is None else np.random.default_rng(seed)
    y0 = 2.0 + gap_m
    return _scenario(
        f"wall-climb-{height_m:g}m-gap{gap_m:g}-p{pitch_deg:g}-t{turn_deg:g}-s{seed}",
        (20.0, 20.0, 20.0),
        _jitter([10.0, 2.0, 2.0], rng),
        _jitter([10.0, min(y0 + 8.0, 18.0), 3.0], rng),
        [_box([0.0, y0, 0.0], [20.0, y0 + 1.0, height_m])],
        resolution_m=resolution_m,
        vehicle=_limits(pitch_deg, turn_deg),
    )


def vertical_shaft(
    *,
    shaft_m: float = 4.0,
    slab_m: float = 3.0,
    pitch_deg: float = 35.0,
    turn_deg: float = 90.0,
    seed: int | None = None,
    resolution_m: float = 1.0,
) -> dict[str, Any]:
    """A 12 x 12 x 14 m map closed by a slab from 5 m to ``5 + slab_m`` except for a square shaft of side
    ``shaft_m`` in its middle; the start is below the slab, the goal above it."""
    rng = None if seed is None else np.random.default_rng(seed)
    lo, hi = 6.0 - shaft_m / 2.0, 6.0 + shaft_m / 2.0
    z0, z1 = 5.0, 5.0 + slab_m
    slab = [
        _box([0.0, 0.0, z0], [lo, 12.0, z1]),
        _box([hi, 0.0, z0], [12.0, 12.0, z1]),
        _box([lo, 0.0, z0], [hi, lo, z1]),
        _box([lo, hi, z0], [hi, 12.0, z1]),
    ]
    return _scenario(
        f"shaft-{shaft_m:g}m-slab{slab_m:g}-p{pitch_deg:g}-t{turn_deg:g}-s{seed}",
        (12.0, 12.0, 14.0),
        _jitter([2.5, 2.5, 2.0], rng),
        _jitter([9.5, 9.5, min(z1 + 3.0, 13.0)], rng),
        slab,
        resolution_m=resolution_m,
        vehicle=_limits(pitch_deg, turn_deg),
    )


def hairpin(
    *,
    corridor_m: float = 3.0,
    turn_deg: float = 45.0,
    pitch_deg: float = 30.0,
    seed: int | None = None,
    resolution_m: float = 1.0,
) -> dict[str, Any]:
    """Two corridors of width ``corridor_m`` along x, separated by a 1 m wall, joined at the far end; the map is
    4 m high, so the turnaround at the far end cannot climb over anything."""
    rng = None if seed is None else np.random.default_rng(seed)
    width = 2.0 * corridor_m + 1.0
    walls = [_box([0.0, corridor_m, 0.0], [16.0, corridor_m + 1.0, 4.0])]
    return _scenario(
        f"hairpin-{corridor_m:g}m-p{pitch_deg:g}-t{turn_deg:g}-s{seed}",
        (20.0, width, 4.0),
        _jitter([1.5, corridor_m / 2.0, 2.0], rng, 0.2),
        _jitter([1.5, corridor_m + 1.0 + corridor_m / 2.0, 2.0], rng, 0.2),
        walls,
        resolution_m=resolution_m,
        vehicle=_limits(pitch_deg, turn_deg),
    )


def slalom(
    *,
    opening_m: float = 3.0,
    turn_deg: float = 60.0,
    pitch_deg: float = 30.0,
    seed: int | None = None,
    resolution_m: float = 1.0,
) -> dict[str, Any]:
    """A 16 x 20 x 5 m map crossed by three full-height walls at y = 5, 10, 15 whose ``opening_m`` wide
    openings alternate between the two ends: the path turns around between every pair of walls."""
    rng = None if seed is None else np.random.default_rng(seed)
    walls = []
    for q, y in enumerate((5.0, 10.0, 15.0)):
        if q % 2 == 0:
            walls.append(_box([0.0, y, 0.0], [16.0 - opening_m, y + 1.0, 5.0]))
        else:
            walls.append(_box([opening_m, y, 0.0], [16.0, y + 1.0, 5.0]))
    return _scenario(
        f"slalom-{opening_m:g}m-p{pitch_deg:g}-t{turn_deg:g}-s{seed}",
        (16.0, 20.0, 5.0),
        _jitter([2.0, 2.0, 2.0], rng),
        _jitter([14.0, 18.0, 3.0], rng),
        walls,
        resolution_m=resolution_m,
        vehicle=_limits(pitch_deg, turn_deg),
    )


def limit_battery(*, size: str = "test", resolution_m: float = 1.0) -> list[dict[str, Any]]:
    """The limit-bound battery: ``size="test"`` (56 cases, for ``tests/planners``) or ``"sweep"`` (204, for
    ``benchmarks/planner_sweep``, which runs it at two resolutions)."""
    full = size == "sweep"
    seeds = (None, 1, 2) if full else (None,)
    docs: list[dict[str, Any]] = []
    pitches = (15.0, 20.0, 25.0, 30.0, 35.0)
    for pitch, turn, seed in itertools.product(pitches, (30.0, 45.0, 60.0, 90.0), seeds):
        height, gap = (16.0, 5.0) if pitch >= 25.0 else (9.0, 4.0)
        docs.append(wall_climb(pitch_deg=pitch, turn_deg=turn, height_m=height, gap_m=gap, seed=seed,
                               resolution_m=resolution_m))  # fmt: skip
    for shaft, slab, pitch, turn, seed in itertools.product(
        (3.0, 4.0, 5.0), (2.0, 4.0), (25.0, 35.0), (30.0, 60.0, 90.0) if full else (30.0, 60.0), seeds
    ):
        docs.append(vertical_shaft(shaft_m=shaft, slab_m=slab, pitch_deg=pitch, turn_deg=turn, seed=seed,
                                   resolution_m=resolution_m))  # fmt: skip
    for corridor, turn, seed in itertools.product((2.0, 3.0, 4.0), (45.0, 60.0), seeds):
        docs.append(hairpin(corridor_m=corridor, turn_deg=turn, seed=seed, resolution_m=resolution_m))
    for opening, turn, seed in itertools.product((2.0, 3.0, 4.0), (45.0, 60.0), seeds):
        docs.append(slalom(opening_m=opening, turn_deg=turn, seed=seed, resolution_m=resolution_m))
    return docs
