"""The world the simulated vehicle flies in: exact distances to obstacles and the motion of moving ones.

All positions are local ENU metres about the scenario home. Distances are from a point to the obstacle's
surface (0 inside), computed exactly in closed form; the simulator's own implementation, independent of the
planner's collision checker.

Moving obstacles follow ``scenarios/README.md`` (circle, line, waypoints, erratic); their motion model is
``sim.motion``, the simulator's own.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from sim.motion import MotionModel
from sim.scenario import SimBox, SimCylinder, SimDynamic, SimScenario, SimSphere

__all__ = ["DynamicTrack", "World"]

FloatArray = npt.NDArray[np.float64]


class DynamicTrack:
    """One moving obstacle: its scenario entry and its motion model (``sim.motion``)."""

    def __init__(self, spec: SimDynamic) -> None:
        self.spec = spec
        self.model = MotionModel(spec.motion)
        self._last: tuple[float, tuple[Any, Any]] | None = None  # the state at the last time asked (a tick asks often)

    def _state(self, t_s: float) -> tuple[Any, Any]:
        last = self._last
        if last is None or last[0] != t_s:
            last = self._last = (t_s, self.model.state(t_s))
        return last[1]

    def arc_m(self, t_s: float) -> float:
        """Arc length travelled at time ``t_s`` (circle motions only)."""
        return self.model.arc_m(t_s)

    def position_enu_m(self, t_s: float) -> FloatArray:
        """Centre of the moving sphere at ``t_s``, ENU metres."""
        return np.array(self._state(t_s)[0])

    def velocity_enu_mps(self, t_s: float) -> FloatArray:
        """Velocity of the centre at ``t_s``, ENU m/s (right-continuous at bounces and corners)."""
        return np.array(self._state(t_s)[1])

    def state(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Position (ENU m) and velocity (ENU m/s) at ``t_s``."""
        pos, vel = self._state(t_s)
        return np.array(pos), np.array(vel)


class World:
    """Static obstacles as arrays for vectorised exact distances, plus the moving obstacles' tracks."""

    def __init__(self, scenario: SimScenario) -> None:
        self.scenario = scenario
        self._box_lo = np.array([b.min_enu_m for b in scenario.boxes], dtype=np.float64).reshape(-1, 3)
        self._box_hi = np.array([b.max_enu_m for b in scenario.boxes], dtype=np.float64).reshape(-1, 3)
        cyl = scenario.cylinders
        self._cyl_xy = np.array([c.center_en_m for c in cyl], dtype=np.float64).reshape(-1, 2)
        self._cyl_r = np.array([c.radius_m for c in cyl], dtype=np.float64)
        self._cyl_z = np.array([(c.z_min_m, c.z_max_m) for c in cyl], dtype=np.float64).reshape(-1, 2)
        self._sph_c = np.array([s.center_enu_m for s in scenario.spheres], dtype=np.float64).reshape(-1, 3)
        self._sph_r = np.array([s.radius_m for s in scenario.spheres], dtype=np.float64)
        self.tracks = tuple(DynamicTrack(spec=d) for d in scenario.dynamic)
        shapes: tuple[SimBox | SimCylinder | SimSphere, ...] = (*scenario.boxes, *scenario.cylinders, *scenario.spheres)
        self.static_labels = tuple(f"obstacles[{shape.index}]" for shape in shapes)

    def static_distances_m(self, pos_enu_m: FloatArray) -> FloatArray:
        """Distance from a point to the surface of every static obstacle (boxes, cylinders, spheres in order)."""
        p = np.asarray(pos_enu_m, dtype=np.float64)
        box = np.linalg.norm(np.maximum(np.maximum(self._box_lo - p, p - self._box_hi), 0.0), axis=1)
        radial = np.maximum(np.hypot(p[0] - self._cyl_xy[:, 0], p[1] - self._cyl_xy[:, 1]) - self._cyl_r, 0.0)
        vertical = np.maximum(np.maximum(self._cyl_z[:, 0] - p[2], p[2] - self._cyl_z[:, 1]), 0.0)
        cyl = np.hypot(radial, vertical)
        sph = np.maximum(np.linalg.norm(self._sph_c - p, axis=1) - self._sph_r, 0.0)
        return np.concatenate((box, cyl, sph))

    def dynamic_positions_enu_m(self, t_s: float) -> dict[str, FloatArray]:
        """Centre of each moving sphere at time ``t_s``, by obstacle id, ENU metres."""
        return {track.spec.id: track.position_enu_m(t_s) for track in self.tracks}

    def nearest_static_m(self, pos_enu_m: FloatArray) -> float:
        """Distance to the nearest static obstacle surface (``inf`` when there is none)."""
        distances = self.static_distances_m(pos_enu_m)
        return float(distances.min()) if distances.size else math.inf

    def dynamic_distances_m(self, pos_enu_m: FloatArray, t_s: float) -> dict[str, float]:
        """Distance from a point to each moving sphere's surface at time ``t_s``, by obstacle id."""
        x, y, z = (float(v) for v in pos_enu_m)
        out = {}
        for track in self.tracks:
            c = track._state(t_s)[0]
            gap = math.sqrt((c[0] - x) ** 2 + (c[1] - y) ** 2 + (c[2] - z) ** 2) - track.spec.radius_m
            out[track.spec.id] = max(gap, 0.0)
        return out

    def inside_bounds(self, pos_enu_m: FloatArray, tolerance_m: float = 1e-6) -> bool:
        """Whether a point lies inside the scenario bounds (the geofence)."""
        low = np.asarray(self.scenario.bounds_min_enu_m) - tolerance_m
        high = np.asarray(self.scenario.bounds_max_enu_m) + tolerance_m
        p = np.asarray(pos_enu_m)
        return bool(np.all(p >= low) and np.all(p <= high))
