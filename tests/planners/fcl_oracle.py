"""An independent geometry oracle for the tests: exact distances from python-fcl (GJK on true shapes)."""

from __future__ import annotations

import itertools

import fcl
import numpy as np
import numpy.typing as npt

from planners import Box, Cylinder, Obstacle, Sphere


def _frame_z_to(direction: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A rotation matrix whose third column is the unit ``direction``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def obstacle_object(o: Obstacle) -> fcl.CollisionObject:
    if isinstance(o, Box):
        low, high = np.asarray(o.min_enu_m), np.asarray(o.max_enu_m)
        return fcl.CollisionObject(fcl.Box(*(high - low)), fcl.Transform((low + high) / 2))
    if isinstance(o, Cylinder):
        centre = np.array([*o.center_en_m, (o.z_min_m + o.z_max_m) / 2])
        return fcl.CollisionObject(fcl.Cylinder(o.radius_m, o.z_max_m - o.z_min_m), fcl.Transform(centre))
    assert isinstance(o, Sphere)
    return fcl.CollisionObject(fcl.Sphere(o.radius_m), fcl.Transform(np.asarray(o.center_enu_m, dtype=float)))


def segment_object(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> fcl.CollisionObject:
    length = float(np.linalg.norm(b - a))
    if length < 1e-12:
        return fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.asarray(a, dtype=float)))
    rotation = _frame_z_to(b - a)
    return fcl.CollisionObject(fcl.Capsule(1e-9, length), fcl.Transform(rotation, (a + b) / 2))


def segment_obstacle_distance(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], o: Obstacle) -> float:
    """Distance from the segment to the obstacle, 0 when they touch (fcl reports a negative depth then)."""
    result = fcl.DistanceResult()
    d = fcl.distance(segment_object(a, b), obstacle_object(o), fcl.DistanceRequest(), result)
    return max(float(d), 0.0)


class ObstacleField:
    """All obstacles of a scenario in an fcl broad-phase manager, for polyline clearance queries."""

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self._objects = [obstacle_object(o) for o in obstacles]
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects(self._objects)
        self._manager.setup()

    def polyline_clearance(self, points: npt.NDArray[np.float64]) -> float:
        """Smallest distance from any segment of the polyline to any obstacle (inf with none)."""
        if not self._objects:
            return float("inf")
        best = float("inf")
        for a, b in itertools.pairwise(points):
            data = fcl.DistanceData()
            self._manager.distance(segment_object(a, b), data, fcl.defaultDistanceCallback)
            best = min(best, max(float(data.result.min_distance), 0.0))
        return best
