"""The world the simulated vehicle flies in: exact distances to obstacles and the motion of moving ones.

All positions are local ENU metres about the scenario home. Distances are from a point to the obstacle's
surface (0 inside), computed exactly in closed form; the simulator's own implementation, independent of the
planner's collision checker.

Moving obstacles follow ``scenarios/README.md``: with ``speeds = default_rng(seed).uniform(low, high, size=n)``,
``speeds[k]`` applies during second ``[k, k+1)``; the arc length is
``s(t) = sum(speeds[:floor(t)]) + speeds[floor(t)] * (t - floor(t))``, the phase ``s / radius`` and the position
``center + radius * (cos phase, sin phase, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from sim.scenario import SimBox, SimCylinder, SimDynamic, SimScenario, SimSphere

__all__ = ["DynamicTrack", "World"]

FloatArray = npt.NDArray[np.float64]


@dataclass(kw_only=True)
class DynamicTrack:
    """One moving obstacle with its speed table, extended on demand (``uniform`` draws are prefix-stable)."""

    spec: SimDynamic
    _cumulative_m: FloatArray = field(default_factory=lambda: np.zeros(1))
    _speeds_mps: FloatArray = field(default_factory=lambda: np.zeros(0))

    def _ensure(self, seconds: int) -> None:
        if self._speeds_mps.size > seconds:
            return
        size = max(64, 2 * (seconds + 1))
        rng = np.random.default_rng(self.spec.seed)
        self._speeds_mps = rng.uniform(self.spec.speed_low_mps, self.spec.speed_high_mps, size=size)
        self._cumulative_m = np.concatenate(([0.0], np.cumsum(self._speeds_mps)))

    def arc_m(self, t_s: float) -> float:
        """Arc length travelled at time ``t_s`` >= 0."""
        if not math.isfinite(t_s) or t_s < 0.0:
            raise ValueError(f"t_s: must be a finite time >= 0, got {t_s!r}")
        whole = math.floor(t_s)
        self._ensure(whole)
        return float(self._cumulative_m[whole] + self._speeds_mps[whole] * (t_s - whole))

    def speed_mps(self, t_s: float) -> float:
        """Speed along the circle during the second containing ``t_s``."""
        whole = math.floor(t_s)
        self._ensure(whole)
        return float(self._speeds_mps[whole])

    def phase_rad(self, t_s: float) -> float:
        radius = self.spec.circle_radius_m
        return self.arc_m(t_s) / radius if radius > 0.0 else 0.0

    def position_enu_m(self, t_s: float) -> FloatArray:
        """Centre of the moving sphere at ``t_s``, ENU metres."""
        phase = self.phase_rad(t_s)
        cx, cy, cz = self.spec.center_enu_m
        r = self.spec.circle_radius_m
        return np.array([cx + r * math.cos(phase), cy + r * math.sin(phase), cz])

    def velocity_enu_mps(self, t_s: float) -> FloatArray:
        """Velocity at ``t_s`` (tangent to the circle, counter-clockwise), ENU m/s."""
        if self.spec.circle_radius_m <= 0.0:
            return np.zeros(3)
        phase, speed = self.phase_rad(t_s), self.speed_mps(t_s)
        return np.array([-speed * math.sin(phase), speed * math.cos(phase), 0.0])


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

    def nearest_static_m(self, pos_enu_m: FloatArray) -> float:
        """Distance to the nearest static obstacle surface (``inf`` when there is none)."""
        distances = self.static_distances_m(pos_enu_m)
        return float(distances.min()) if distances.size else math.inf

    def dynamic_distances_m(self, pos_enu_m: FloatArray, t_s: float) -> dict[str, float]:
        """Distance from a point to each moving sphere's surface at time ``t_s``, by obstacle id."""
        p = np.asarray(pos_enu_m, dtype=np.float64)
        return {
            track.spec.id: max(float(np.linalg.norm(track.position_enu_m(t_s) - p)) - track.spec.radius_m, 0.0)
            for track in self.tracks
        }

    def inside_bounds(self, pos_enu_m: FloatArray, tolerance_m: float = 1e-6) -> bool:
        """Whether a point lies inside the scenario bounds (the geofence)."""
        low = np.asarray(self.scenario.bounds_min_enu_m) - tolerance_m
        high = np.asarray(self.scenario.bounds_max_enu_m) + tolerance_m
        p = np.asarray(pos_enu_m)
        return bool(np.all(p >= low) and np.all(p <= high))
