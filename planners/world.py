"""The world model and the collision checker every planner sees geometry through (OMPL's ``StateValidityChecker``
and ``MotionValidator`` in one object).

- Grid nodes sit at the cell centres, ``bounds.min + (index + 1/2) * resolution_m`` (``node_offset``); a node is
  free when its exact distance to every true obstacle is at least ``r_safe`` (= vehicle radius + safety margin).
  Cell centres matter on maps whose obstacles sit on the metre grid, like the paper's: a node on a box face is
  blocked, while a node between two boxes one cell apart is free (measured on paper-map4: 72.4 m against 80.2 m
  for the plain A* path with nodes at the cell corners).
- ``check_motion(a, b)`` is the swept-capsule test: every point of the segment keeps ``r_safe`` from every true
  obstacle (exact, see ``world_kernels``) and the climb or dive angle is at most ``max_pitch_deg`` (paper eq. 34).
- The node clearance field (exact, capped) lets the search accept most short moves without a segment query:
  no obstacle enters the ball of radius c(a) about a node a, so a move whose r_safe-capsule lies in the union of
  the two end balls is free (``search_kernels.clearance_proves_free``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.admission import lattice_shape, packed_clipped
from planners.scenario import Scenario
from planners.world_kernels import (
    build_broadphase,
    clearance_field,
    min_segment_clearance,
    segment_free,
    segments_free,
)

__all__ = ["CollisionChecker", "World", "build_world"]

Points3 = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class World:
    """Grid, packed obstacles, broad phase and clearance field of one scenario (read-only arrays).

    ``origin_m`` is the position of node (0, 0, 0) and the corner of broad-phase cell (0, 0, 0); ``lower_m`` and
    ``upper_m`` are the bounds. Broad-phase indices are clamped to the grid, so points between the bounds and
    the outer nodes fall in the outer cells, where the obstacles near them are listed too.
    """

    origin_m: npt.NDArray[np.float64]
    lower_m: npt.NDArray[np.float64]
    upper_m: npt.NDArray[np.float64]
    resolution_m: float
    shape: npt.NDArray[np.int64]
    cells: npt.NDArray[np.int64]
    kinds: npt.NDArray[np.int64]
    params: npt.NDArray[np.float64]
    aabbs: npt.NDArray[np.float64]
    cell_start: npt.NDArray[np.int64]
    cell_items: npt.NDArray[np.int32]
    clearance_m: npt.NDArray[np.float64]
    r_safe_m: float
    max_pitch_deg: float

    @property
    def tan_pitch(self) -> float:
        return math.tan(math.radians(self.max_pitch_deg)) if self.max_pitch_deg < 90.0 else math.inf

    def node_position(self, index: npt.NDArray[np.int64]) -> Points3:
        """ENU position (m) of grid nodes given as ``(..., 3)`` integer indices."""
        return np.asarray(self.origin_m + np.asarray(index, dtype=np.float64) * self.resolution_m)


def build_world(
    scenario: Scenario,
    *,
    longest_move_cells: float = math.sqrt(3.0),
    node_offset: float = 0.5,
    resolution_m: float | None = None,
) -> World:
    """Build the world model of a scenario (grid, broad phase, clearance field).

    The clearance field only has to resolve distances up to ``r_safe`` plus half the longest move to prove moves
    free, so it is capped there (``longest_move_cells`` in grid cells: sqrt(3) for 26 moves, sqrt(12) for 98).
    ``node_offset`` places the nodes within their cells, in cells (0.5: centres; 0: corners).
    ``resolution_m`` overrides the scenario's cell size.
    """
    if not 0.0 <= node_offset < 1.0:
        raise ValueError(f"node_offset: must be in [0, 1), got {node_offset!r}")
    lower = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
    upper = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64)
    res = scenario.resolution_m if resolution_m is None else resolution_m
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"resolution_m: must be a finite number > 0, got {res!r}")
    origin = lower + node_offset * res
    shape = lattice_shape(lower, upper, res, node_offset)
    cells = np.maximum(shape - 1, 1).astype(np.int64)
    kinds, params, aabbs = packed_clipped(scenario, res)
    r_safe = scenario.vehicle.r_safe_m
    cap = r_safe + 0.5 * longest_move_cells * res + 0.01
    clearance = clearance_field(origin, res, shape, kinds, params, aabbs, cap)
    cell_start, cell_items = build_broadphase(origin, res, cells, aabbs, r_safe + 1e-6)
    return World(
        origin_m=origin,
        lower_m=lower,
        upper_m=upper,
        resolution_m=res,
        shape=shape,
        cells=cells,
        kinds=kinds,
        params=params,
        aabbs=aabbs,
        cell_start=cell_start,
        cell_items=cell_items,
        clearance_m=clearance,
        r_safe_m=r_safe,
        max_pitch_deg=scenario.vehicle.max_pitch_deg,
    )


def pitch_ok(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], tan_pitch: float) -> bool:
    """Climb or dive angle of the segment within the limit (paper eq. 34), with a 1e-9 tolerance."""
    dz = abs(float(b[2] - a[2]))
    horizontal = math.hypot(float(b[0] - a[0]), float(b[1] - a[1]))
    return dz <= tan_pitch * horizontal + 1e-9


class CollisionChecker:
    """Exact validity of points and motions against the true obstacle shapes of a ``World``."""

    def __init__(self, world: World) -> None:
        self.world = world
        self._stamps = np.zeros(world.kinds.shape[0] + 1, dtype=np.int64)
        self._scratch = np.zeros(8, dtype=np.float64)

    @property
    def r_safe_m(self) -> float:
        return self.world.r_safe_m

    def in_bounds(self, point: npt.NDArray[np.float64]) -> bool:
        w = self.world
        p = np.asarray(point)
        if p.shape == (3,):  # in Python floats (the same comparisons): numpy's calls cost 5-10 us per point
            lo, hi, q = w.lower_m.tolist(), w.upper_m.tolist(), p.tolist()
            return all(lo[k] - 1e-9 <= q[k] <= hi[k] + 1e-9 for k in range(3))
        return bool(np.all(p >= w.lower_m - 1e-9) and np.all(p <= w.upper_m + 1e-9))

    def clearance(self, point: npt.NDArray[np.float64]) -> float:
        """Exact distance (m) from a point to the nearest obstacle (``inf`` with none)."""
        p = np.asarray(point, dtype=np.float64).reshape(1, 3)
        distance, _, _ = min_segment_clearance(np.vstack([p, p]), self.world.kinds, self.world.params, self.world.aabbs)
        return float(distance)

    def is_valid(self, point: npt.NDArray[np.float64]) -> bool:
        """In bounds and at least ``r_safe`` from every obstacle."""
        p = np.asarray(point, dtype=np.float64)
        return self.in_bounds(p) and self.segment_free(p, p)

    def _query(self) -> tuple[Any, ...]:
        """The arguments after the segment's end points that ``world_kernels.segment_free(s)`` take."""
        w = self.world
        return (w.r_safe_m, w.origin_m, w.resolution_m, *self.geo())

    def segment_free(self, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> bool:
        """Every point of the segment keeps ``r_safe`` from every obstacle (exact swept-capsule test)."""
        return bool(segment_free(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64), *self._query()))

    def segments_free(self, a: Points3, b: Points3) -> npt.NDArray[np.bool_]:
        """``segment_free`` for each row pair of two ``(K, 3)`` arrays."""
        pa = np.ascontiguousarray(a, dtype=np.float64)
        pb = np.ascontiguousarray(b, dtype=np.float64)
        return np.asarray(segments_free(pa, pb, *self._query()))

    def geo(self) -> tuple[npt.NDArray[np.int64], ...]:
        """The broad-phase tuple the numba search kernels take."""
        w = self.world
        return (w.cells, w.cell_start, w.cell_items, w.kinds, w.params, w.aabbs, self._stamps, self._scratch)  # type: ignore[return-value]

    def check_motion(self, a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> bool:
        """The straight motion ``a -> b`` is flyable: end points in bounds, pitch within limit, capsule free."""
        return (
            self.in_bounds(a) and self.in_bounds(b) and pitch_ok(a, b, self.world.tan_pitch) and self.segment_free(a, b)
        )

    def check_path(self, points: Points3) -> bool:
        """Every segment of the polyline is a flyable motion (``check_motion``)."""
        pts = np.asarray(points, dtype=np.float64)
        return all(self.check_motion(pts[i], pts[i + 1]) for i in range(len(pts) - 1))

    def path_clearance(self, points: Points3) -> tuple[float, int, int]:
        """Exact minimum distance of a polyline to the obstacles: ``(distance_m, segment, obstacle)``."""
        pts = np.ascontiguousarray(points, dtype=np.float64)
        if pts.shape[0] == 1:
            pts = np.vstack([pts, pts])
        distance, seg, obs = min_segment_clearance(pts, self.world.kinds, self.world.params, self.world.aabbs)
        return float(distance), int(seg), int(obs)
