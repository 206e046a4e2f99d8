"""Path encodings and the shared objective of the metaheuristic baselines (the harness note, Sec. 3, E1 and E4).

- ``CartesianWaypoints`` (E4, the default of every metaheuristic): K free intermediate waypoints
  ``(x, y, z)`` in the bounds shrunk by 0.5 m, D = 3K, joined by straight legs S -> w1 ... wK -> G. Straight
  legs keep the paper's polyline metrics (turning points, J3) well defined.
- ``SphericalChain`` (E1, SPSO of Phung & Ha 2021, code ``duongpm/SPSO``): n nodes, each a leg
  ``(r, psi, phi)`` from the previous node: length ``r in [0, 2|SG|/n]``, elevation ``psi`` within the pitch
  limit (SPSO: +-pi/4), absolute azimuth ``phi`` within +-pi/4 of the start-goal heading. The chain is clamped
  to the bounds and the goal is appended whether the chain reaches it or not. SPSO's ``x = r cos(psi) sin(phi)``
  (with ``phi0 = atan2(dy, dx)``) is a quirk of its code; here ``x = r cos(psi) cos(phi)``.

The objective (the same for every metaheuristic, so that they optimise what they are judged on):

    F = 0.25 (J1/J1' + J2/J2' + J3/J3' + J4/J4') + 100 Pen + 10 Pitch + M n_bad

with the paper's J1 length, J2 height standard deviation (exact for a polyline, by arc length), J3 total turn
and J4 = 1 / minimum clearance, scaled by fixed per-map references (eq. 42 needs the compared set, which an
optimiser does not have): J1' = |SG|, J2' = max(std of z along SG, 1 m), J3' = pi, J4' = 1 / r_safe.
``Pen`` is the graded penetration ``integral of max(0, r_safe + 0.3 - d(p)) ds`` along the path and J4's
clearance is the minimum of ``d`` over the same samples, ``d`` interpolated from an exact clearance field
(``world_kernels.clearance_field`` at about 0.25 m, capped). ``Pitch`` sums each leg's climb beyond the
limit, ``sum max(0, |dz| - tan(pitch_max) |dxy|)``. ``n_bad`` counts the legs the project's exact
``CollisionChecker.segments_free`` rejects, the legs over the pitch limit and the vertices over the turn
limit; ``M`` is the map diagonal, so any flyable path costs less than any path with a bad leg. The penalty
terms only rank candidates: whether the returned path is flyable is decided by the pipeline's end check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.baselines.waypoints_kernel import sampled_clearance
from planners.world import CollisionChecker, Points3
from planners.world_kernels import clearance_field

__all__ = ["CartesianWaypoints", "ClearanceGrid", "PathObjective", "SphericalChain", "default_waypoints"]

_MARGIN_M = 0.5
_PEN_BAND_M = 0.3
_LAMBDA_PEN = 100.0
_LAMBDA_PITCH = 10.0
_SAMPLE_M = 0.25
_MAX_FIELD_NODES = 4_000_000

Array = npt.NDArray[np.float64]


def default_waypoints(start: Points3, goal: Points3) -> int:
    """K = 5 per 40 m of start-goal distance (5 on the paper's 20 m maps, 10 on its 50 m maps), at most 16."""
    return int(min(16, 5 * max(1, math.ceil(float(np.linalg.norm(goal - start)) / 40.0))))


@dataclass(frozen=True, kw_only=True, eq=False)
class ClearanceGrid:
    """Exact obstacle distance at the nodes of a fine grid over the bounds (capped), trilinearly interpolated."""

    origin_m: Array
    step_m: float
    shape: npt.NDArray[np.int64]
    values_m: Array

    @classmethod
    def build(cls, checker: CollisionChecker, cap_m: float, step_m: float = _SAMPLE_M) -> ClearanceGrid:
        w = checker.world
        extent = w.upper_m - w.lower_m
        # keep the field to a few million nodes on large maps
        step = max(step_m, float(np.prod(extent) / _MAX_FIELD_NODES) ** (1.0 / 3.0))
        shape = (np.floor(extent / step + 1e-9) + 1).astype(np.int64)
        values = clearance_field(w.lower_m.copy(), step, shape, w.kinds, w.params, w.aabbs, cap_m)
        return cls(origin_m=w.lower_m.copy(), step_m=step, shape=shape, values_m=values.reshape(tuple(shape)))


def _shrunk_bounds(checker: CollisionChecker) -> tuple[Array, Array]:
    w = checker.world
    lower = w.lower_m + _MARGIN_M
    upper = w.upper_m - _MARGIN_M
    return np.minimum(lower, (w.lower_m + w.upper_m) / 2), np.maximum(upper, (w.lower_m + w.upper_m) / 2)


@dataclass(frozen=True, kw_only=True, eq=False)
class CartesianWaypoints:
    """E4: ``(P, 3K)`` decision vectors <-> ``(P, K + 2, 3)`` polylines from the start to the goal."""

    start: Array
    goal: Array
    count: int
    lower: Array
    upper: Array

    @classmethod
    def build(cls, checker: CollisionChecker, start: Array, goal: Array, count: int) -> CartesianWaypoints:
        lo, hi = _shrunk_bounds(checker)
        return cls(start=start, goal=goal, count=count, lower=np.tile(lo, count), upper=np.tile(hi, count))

    def init_box(self, spread: float) -> tuple[Array, Array]:
        """The box initial populations are drawn in: waypoints evenly spaced on SG, +- ``spread / 2`` of the
        bounds' range (clipped to the bounds); ``spread = 1`` is the whole box."""
        frac = np.arange(1, self.count + 1)[:, None] / (self.count + 1)
        line = (self.start + frac * (self.goal - self.start)).ravel()
        half = 0.5 * spread * (self.upper - self.lower)
        return np.maximum(line - half, self.lower), np.minimum(line + half, self.upper)

    def decode(self, X: Array) -> Array:
        P = X.shape[0]
        inner = np.clip(X, self.lower, self.upper).reshape(P, self.count, 3)
        ends = np.broadcast_to(self.start, (P, 1, 3)), np.broadcast_to(self.goal, (P, 1, 3))
        return np.concatenate([ends[0], inner, ends[1]], axis=1)


@dataclass(frozen=True, kw_only=True, eq=False)
class SphericalChain:
    """E1: ``(P, 3n)`` vectors ``(r_1, psi_1, phi_1, ...)`` <-> ``(P, n + 2, 3)`` polylines (goal appended)."""

    start: Array
    goal: Array
    count: int
    lower: Array
    upper: Array
    box_lower: Array
    box_upper: Array

    @classmethod
    def build(
        cls, checker: CollisionChecker, start: Array, goal: Array, count: int, max_pitch_deg: float
    ) -> SphericalChain:
        d = goal - start
        phi0 = math.atan2(float(d[1]), float(d[0]))
        psi = min(math.pi / 4, math.radians(max_pitch_deg))
        r_max = 2.0 * float(np.linalg.norm(d)) / count
        lo = np.tile([0.0, -psi, phi0 - math.pi / 4], count)
        hi = np.tile([r_max, psi, phi0 + math.pi / 4], count)
        box_lo, box_hi = _shrunk_bounds(checker)
        return cls(start=start, goal=goal, count=count, lower=lo, upper=hi, box_lower=box_lo, box_upper=box_hi)

    def init_box(self, spread: float) -> tuple[Array, Array]:
        """SPSO draws its particles uniformly in the whole decision box (``spread`` is not used)."""
        return self.lower.copy(), self.upper.copy()

    def decode(self, X: Array) -> Array:
        P = X.shape[0]
        v = np.clip(X, self.lower, self.upper).reshape(P, self.count, 3)
        r, psi, phi = v[..., 0], v[..., 1], v[..., 2]
        legs = np.stack([r * np.cos(psi) * np.cos(phi), r * np.cos(psi) * np.sin(phi), r * np.sin(psi)], axis=-1)
        nodes = np.empty((P, self.count, 3))
        current = np.broadcast_to(self.start, (P, 3)).copy()
        for k in range(self.count):  # clamp each node to the bounds, as SPSO does, before the next leg
            current = np.clip(current + legs[:, k], self.box_lower, self.box_upper)
            nodes[:, k] = current
        ends = np.broadcast_to(self.start, (P, 1, 3)), np.broadcast_to(self.goal, (P, 1, 3))
        return np.concatenate([ends[0], nodes, ends[1]], axis=1)


def _vertex_turns_rad(paths: Array) -> Array:
    """``(P, n - 2)`` turning angles of ``(P, n, 3)`` polylines (zero-length legs turn by 0)."""
    d = np.diff(paths, axis=1)
    a, b = d[:, :-1], d[:, 1:]
    na, nb = np.linalg.norm(a, axis=2), np.linalg.norm(b, axis=2)
    denom = na * nb
    cos = np.divide(np.einsum("pij,pij->pi", a, b), denom, out=np.ones_like(denom), where=denom > 1e-12)
    return np.asarray(np.arccos(np.clip(cos, -1.0, 1.0)))


@dataclass(frozen=True, kw_only=True, eq=False)
class PathObjective:
    """The shared objective F of a batch of polylines (see the module docstring)."""

    checker: CollisionChecker
    field: ClearanceGrid
    start: Array
    goal: Array
    max_turn_rad: float

    @classmethod
    def build(cls, checker: CollisionChecker, start: Array, goal: Array, max_turn_deg: float) -> PathObjective:
        grid = ClearanceGrid.build(checker, cap_m=checker.r_safe_m + 1.5)
        return cls(checker=checker, field=grid, start=start, goal=goal, max_turn_rad=math.radians(max_turn_deg))

    def bad_legs(self, paths: Array) -> npt.NDArray[np.int64]:
        """Per path: legs the exact checker or the pitch limit rejects, plus vertices over the turn limit."""
        P, n, _ = paths.shape
        a = np.ascontiguousarray(paths[:, :-1].reshape(-1, 3))
        b = np.ascontiguousarray(paths[:, 1:].reshape(-1, 3))
        free = self.checker.segments_free(a, b).reshape(P, n - 1)
        d = b - a
        steep = (np.abs(d[:, 2]) > self.checker.world.tan_pitch * np.hypot(d[:, 0], d[:, 1]) + 1e-9).reshape(P, n - 1)
        sharp = _vertex_turns_rad(paths) > self.max_turn_rad + 1e-9
        return np.asarray(np.sum(~free | steep, axis=1) + np.sum(sharp, axis=1), dtype=np.int64)

    def __call__(self, paths: Array) -> Array:
        w = self.checker.world
        d = np.diff(paths, axis=1)
        seg = np.linalg.norm(d, axis=2)
        length = seg.sum(axis=1)
        # height standard deviation along the arc length (exact for straight legs)
        za, zb = paths[:, :-1, 2], paths[:, 1:, 2]
        safe_len = np.maximum(length, 1e-12)
        mean = np.sum(seg * (za + zb) / 2, axis=1) / safe_len
        mean_sq = np.sum(seg * (za * za + za * zb + zb * zb) / 3, axis=1) / safe_len
        height_std = np.sqrt(np.maximum(mean_sq - mean * mean, 0.0))
        turn = _vertex_turns_rad(paths).sum(axis=1)
        penetration, min_clearance = self._sampled_clearance(paths)
        tan_pitch = w.tan_pitch if math.isfinite(w.tan_pitch) else 1e12
        pitch = np.sum(np.maximum(np.abs(d[..., 2]) - tan_pitch * np.hypot(d[..., 0], d[..., 1]), 0.0), axis=1)
        sg = self.goal - self.start
        j1 = max(float(np.linalg.norm(sg)), 1e-9)
        j2 = max(abs(float(sg[2])) / math.sqrt(12.0), 1.0)
        r_safe = self.checker.r_safe_m
        j4 = r_safe / np.maximum(min_clearance, 0.05)
        diagonal = float(np.linalg.norm(w.upper_m - w.lower_m))
        cost = 0.25 * (length / j1 + height_std / j2 + turn / math.pi + j4)
        return np.asarray(
            cost + _LAMBDA_PEN * penetration + _LAMBDA_PITCH * pitch + diagonal * self.bad_legs(paths),
            dtype=np.float64,
        )

    def _sampled_clearance(self, paths: Array) -> tuple[Array, Array]:
        """Per path: ``integral max(0, r_safe + 0.3 - d) ds`` and ``min d``, sampled every ~0.25 m."""
        g = self.field
        band = self.checker.r_safe_m + _PEN_BAND_M
        pen, low = sampled_clearance(np.ascontiguousarray(paths), g.origin_m, g.step_m, g.values_m, band, _SAMPLE_M)
        return np.asarray(pen), np.asarray(low)
