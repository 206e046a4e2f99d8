"""Synthetic scenario builders (``msf-scenario/1`` dicts) for tests, the demo and benchmarks.

Each builder is deterministic for a given seed and returns a plain dict that ``load_scenario`` accepts:
a forest of cylinders, city blocks, a wall with a small window, a U-shaped trap, a wall to climb over under a
tight pitch limit, an enclosed goal (no path), and large random maps for benchmarks.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

__all__ = [
    "city_blocks",
    "climb_wall",
    "cylinder_forest",
    "enclosed_goal",
    "random_boxes",
    "u_trap",
    "window_wall",
]

_HOME = {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0}
_VEHICLE = {
    "radius_m": 0.3,
    "safety_margin_m": 0.2,
    "cruise_speed_mps": 2.0,
    "max_speed_mps": 5.0,
    "min_speed_mps": 0.0,
    "max_accel_mps2": 3.0,
    "max_yaw_rate_dps": 90.0,
    "max_turn_deg": 90.0,
    "max_pitch_deg": 45.0,
}


def _scenario(
    name: str,
    size: tuple[float, float, float],
    start: list[float],
    goal: list[float],
    obstacles: list[dict[str, Any]],
    *,
    resolution_m: float = 1.0,
    vehicle: dict[str, float] | None = None,
) -> dict[str, Any]:
    limits = copy.deepcopy(_VEHICLE)
    limits.update(vehicle or {})
    return {
        "format": "msf-scenario/1",
        "name": name,
        "frame": "ENU",
        "bounds": {"min": [0.0, 0.0, 0.0], "max": list(size)},
        "resolution_m": resolution_m,
        "start": start,
        "goal": goal,
        "home": dict(_HOME),
        "vehicle": limits,
        "obstacles": obstacles,
    }


def _far_enough(point: np.ndarray, keep_out: list[list[float]], distance: float) -> bool:
    return all(np.linalg.norm(point[:2] - np.asarray(p[:2])) > distance for p in keep_out)


def cylinder_forest(seed: int = 0, *, count: int = 60, resolution_m: float = 1.0) -> dict[str, Any]:
    """Vertical trees of radius 0.3-0.9 m on a 30 x 30 x 12 m plot, start and goal at non-integer points."""
    rng = np.random.default_rng(seed)
    start, goal = [1.3, 1.7, 2.4], [28.6, 27.9, 6.3]
    trees: list[dict[str, Any]] = []
    while len(trees) < count:
        c = rng.uniform([2.0, 2.0], [28.0, 28.0])
        if _far_enough(c, [start, goal], 2.5):
            r = float(rng.uniform(0.3, 0.9))
            trees.append({"type": "cylinder", "center": c.tolist(), "radius": r, "z_min": 0.0, "z_max": 12.0})
    return _scenario(f"forest-{seed}", (30.0, 30.0, 12.0), start, goal, trees, resolution_m=resolution_m)


def city_blocks(seed: int = 0, *, resolution_m: float = 1.0) -> dict[str, Any]:
    """A 6 x 6 grid of buildings 3-5 m wide with streets between them, heights 6-25 m; altitude limit 30 m."""
    rng = np.random.default_rng(seed)
    blocks: list[dict[str, Any]] = []
    for i in range(6):
        for j in range(6):
            x0, y0 = 3.0 + i * 7.0, 3.0 + j * 7.0
            w, d = rng.uniform(3.0, 5.0, size=2)
            blocks.append({"type": "box", "min": [x0, y0, 0.0], "max": [x0 + w, y0 + d, float(rng.uniform(6.0, 25.0))]})
    return _scenario(
        f"city-{seed}", (46.0, 46.0, 30.0), [0.6, 1.1, 3.3], [44.7, 45.2, 12.8], blocks, resolution_m=resolution_m
    )


def window_wall(*, resolution_m: float = 1.0, window_m: float = 2.0) -> dict[str, Any]:
    """A full-height wall across the map with one square window; the only way through is the window."""
    half = window_m / 2.0
    cx, cz = 12.0, 6.0
    wall = [
        {"type": "box", "min": [0.0, 9.5, 0.0], "max": [cx - half, 10.5, 12.0]},
        {"type": "box", "min": [cx + half, 9.5, 0.0], "max": [20.0, 10.5, 12.0]},
        {"type": "box", "min": [cx - half, 9.5, 0.0], "max": [cx + half, 10.5, cz - half]},
        {"type": "box", "min": [cx - half, 9.5, cz + half], "max": [cx + half, 10.5, 12.0]},
    ]
    return _scenario("window", (20.0, 20.0, 12.0), [3.2, 2.7, 2.5], [16.4, 17.6, 8.9], wall, resolution_m=resolution_m)


def u_trap(*, resolution_m: float = 1.0) -> dict[str, Any]:
    """A U-shaped wall open away from the goal, with the start inside it: the greedy direction is a dead end."""
    walls = [
        {"type": "box", "min": [8.0, 14.0, 0.0], "max": [22.0, 15.0, 10.0]},
        {"type": "box", "min": [8.0, 5.0, 0.0], "max": [9.0, 15.0, 10.0]},
        {"type": "box", "min": [21.0, 5.0, 0.0], "max": [22.0, 15.0, 10.0]},
    ]
    return _scenario(
        "u-trap", (30.0, 30.0, 10.0), [15.3, 10.4, 3.1], [15.2, 25.6, 3.4], walls, resolution_m=resolution_m
    )


def climb_wall(*, resolution_m: float = 1.0, max_pitch_deg: float = 20.0) -> dict[str, Any]:
    """A wall across the whole map that must be climbed over, under a tight pitch limit."""
    wall = [{"type": "box", "min": [0.0, 19.0, 0.0], "max": [16.0, 21.0, 8.0]}]
    return _scenario(
        "climb-wall",
        (16.0, 40.0, 14.0),
        [7.6, 2.3, 1.4],
        [8.4, 37.8, 1.7],
        wall,
        resolution_m=resolution_m,
        vehicle={"max_pitch_deg": max_pitch_deg},
    )


def enclosed_goal(*, resolution_m: float = 1.0) -> dict[str, Any]:
    """The goal sits in a closed box-shaped room: no path exists."""
    room = [
        {"type": "box", "min": [10.0, 10.0, 0.0], "max": [16.0, 11.0, 8.0]},
        {"type": "box", "min": [10.0, 15.0, 0.0], "max": [16.0, 16.0, 8.0]},
        {"type": "box", "min": [10.0, 10.0, 0.0], "max": [11.0, 16.0, 8.0]},
        {"type": "box", "min": [15.0, 10.0, 0.0], "max": [16.0, 16.0, 8.0]},
        {"type": "box", "min": [10.0, 10.0, 7.0], "max": [16.0, 16.0, 8.0]},
        {"type": "box", "min": [10.0, 10.0, 0.0], "max": [16.0, 16.0, 1.0]},
    ]
    return _scenario(
        "enclosed", (25.0, 25.0, 10.0), [2.0, 2.0, 2.0], [13.0, 13.0, 4.0], room, resolution_m=resolution_m
    )


def random_boxes(
    seed: int, *, size: tuple[float, float, float] = (200.0, 200.0, 50.0), count: int = 8000, max_side_m: float = 2.0
) -> dict[str, Any]:
    """Random ground-standing integer boxes like the paper's maps 4-6, scaled up (benchmarks)."""
    rng = np.random.default_rng(seed)
    start = [2.0, 2.0, 3.0]
    goal = [size[0] - 1.0, size[1] - 1.0, size[2] * 0.75]
    boxes: list[dict[str, Any]] = []
    while len(boxes) < count:
        x, y = rng.integers(1, int(size[0]) - 3), rng.integers(1, int(size[1]) - 3)
        w, d = rng.integers(1, int(max_side_m) + 1, size=2)
        if not _far_enough(np.array([x + w / 2, y + d / 2]), [start, goal], 3.0):
            continue
        h = int(rng.integers(2, int(size[2])))
        boxes.append({"type": "box", "min": [int(x), int(y), 0], "max": [int(x + w), int(y + d), h]})
    return _scenario(f"random-{seed}", size, start, goal, boxes)
