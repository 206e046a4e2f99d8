"""Space-time certificate of solvability: does a flyable trajectory from start to goal exist that keeps ``r_safe``
from every static and every moving obstacle, knowing the obstacles' whole future?

An offline search, for benchmark generation (it knows what no avoider knows): weighted A* on an
``(x, y, z, t)`` lattice (default 0.5 m and 0.25 s, lattice origin at the start point) whose moves keep the
speed at most ``max_speed_mps`` and the climb angle within ``max_pitch_deg`` (acceleration and turn rate are not
modelled: the certificate is a relaxation in those two limits). Every step is checked over its whole duration,
conservatively (``planners.spacetime_kernels``): a found path is a proof; a failure within the time limit or the
expansion budget is only "not certified". The heuristic is the static distance to the goal (Dijkstra on the
lattice) at the top lattice speed, weighted (``weight`` > 1 trades optimality of the arrival time for speed: any
path within the time limit certifies).

The vehicle leaves the start point at ``depart_s`` (simulation time of the scenario's obstacle motions) and must
reach the goal point before ``depart_s + time_limit_s``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planners.dynamic import max_speed_mps, positions_enu_m
from planners.scenario import Scenario
from planners.spacetime_kernels import BUDGET, FOUND, distance_to_goal, spacetime_astar, step_distance
from planners.world import CollisionChecker, build_world
from planners.world_kernels import clearance_field, min_segment_clearance

__all__ = ["Certificate", "CertificateStatus", "SpaceTimeParams", "certify", "lattice_moves"]

Points3 = npt.NDArray[np.float64]


class CertificateStatus(enum.Enum):
    FOUND = "found"
    NO_PATH = "no_path"  # the lattice search space within the time limit is exhausted
    BUDGET = "budget"  # the expansion budget ran out first
    INVALID = "invalid"  # the start point itself is not clear at departure


@dataclass(frozen=True, kw_only=True)
class SpaceTimeParams:
    """Lattice and budget of the certifier."""

    time_limit_s: float
    resolution_m: float = 0.5
    dt_s: float = 0.25
    weight: float = 2.0
    max_expansions: int = 2_000_000
    max_speed_mps: float | None = None  # a tighter speed cap than the vehicle's max_speed_mps (None: the vehicle's)

    def __post_init__(self) -> None:
        for name in ("time_limit_s", "resolution_m", "dt_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.weight) and self.weight >= 1.0):
            raise ValueError(f"weight: must be >= 1, got {self.weight!r}")
        if self.max_expansions < 1:
            raise ValueError(f"max_expansions: must be >= 1, got {self.max_expansions!r}")
        if self.max_speed_mps is not None and not (math.isfinite(self.max_speed_mps) and self.max_speed_mps > 0.0):
            raise ValueError(f"max_speed_mps: must be a finite number > 0, got {self.max_speed_mps!r}")


@dataclass(frozen=True, kw_only=True)
class Certificate:
    """The search's outcome; for ``FOUND`` the trajectory (positions at ``times_s``) and its clearances."""

    status: CertificateStatus
    path_enu_m: Points3
    times_s: npt.NDArray[np.float64]
    expansions: int
    min_static_m: float  # exact distance of the path polyline to the static obstacles (surface)
    min_dynamic_m: float  # conservative lower bound of the surface distance to the moving obstacles

    @property
    def found(self) -> bool:
        return self.status is CertificateStatus.FOUND

    @property
    def duration_s(self) -> float:
        """Time from departure to arrival at the goal (``inf`` when not found)."""
        return float(self.times_s[-1] - self.times_s[0]) if self.found else math.inf

    @property
    def min_clearance_m(self) -> float:
        return min(self.min_static_m, self.min_dynamic_m)


def lattice_moves(resolution_m: float, dt_s: float, max_speed_mps: float, max_pitch_deg: float) -> np.ndarray:
    """Integer moves ``(M, 3)`` of one time step: speed ``|d| res / dt <= max_speed``, climb within the pitch
    limit (``|dk| <= tan(pitch) * |(di, dj)|``), the zero move (hover) included."""
    reach = math.floor(max_speed_mps * dt_s / resolution_m + 1e-9)
    tan_pitch = math.tan(math.radians(max_pitch_deg)) if max_pitch_deg < 90.0 else math.inf
    moves = []
    for di in range(-reach, reach + 1):
        for dj in range(-reach, reach + 1):
            for dk in range(-reach, reach + 1):
                length = resolution_m * math.sqrt(di * di + dj * dj + dk * dk)
                if length > max_speed_mps * dt_s + 1e-9:
                    continue
                if abs(dk) > tan_pitch * math.hypot(di, dj) + 1e-9:
                    continue
                moves.append((di, dj, dk))
    return np.array(moves, dtype=np.int64).reshape(-1, 3)


def _failed(status: CertificateStatus, expansions: int = 0) -> Certificate:
    return Certificate(
        status=status,
        path_enu_m=np.zeros((0, 3)),
        times_s=np.zeros(0),
        expansions=expansions,
        min_static_m=math.nan,
        min_dynamic_m=math.nan,
    )


def _path_dynamic_clearance(
    path: Points3, steps: npt.NDArray[np.int64], obs: np.ndarray, radius: np.ndarray, max_step: np.ndarray
) -> float:
    best = math.inf
    for q in range(len(path) - 1):
        a, b, n = path[q], path[q + 1], int(steps[q])
        for k in range(radius.shape[0]):
            d = step_distance(a[0], a[1], a[2], b[0], b[1], b[2], obs, obs[1:], n, k, max_step) - radius[k]
            best = min(best, float(d))
    return best


def _goal_node(
    goal: Points3,
    origin: Points3,
    res: float,
    shape: npt.NDArray[np.int64],
    clearance: npt.NDArray[np.float64],
    checker: CollisionChecker,
    reach_m: float,
    max_pitch_deg: float,
) -> int:
    """The lattice node nearest the goal point from which one step (within ``reach_m``, the speed limit, and the
    pitch limit) reaches it with a statically free segment; -1 when there is none."""
    r_safe = checker.r_safe_m
    tan_pitch = math.tan(math.radians(max_pitch_deg)) if max_pitch_deg < 90.0 else math.inf
    base = np.round((goal - origin) / res).astype(np.int64)
    ny, nz = int(shape[1]), int(shape[2])
    offsets = np.stack(np.meshgrid(*[np.arange(-2, 3)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    candidates = []
    for offset in offsets:
        index = base + offset
        if np.any(index < 0) or np.any(index >= shape):
            continue
        node = int((index[0] * ny + index[1]) * nz + index[2])
        point = origin + index * res
        gap = goal - point
        distance = float(np.linalg.norm(gap))
        if (
            distance > reach_m
            or clearance[node] < r_safe
            or abs(gap[2]) > tan_pitch * math.hypot(gap[0], gap[1]) + 1e-9
        ):
            continue
        candidates.append((distance, node, point))
    for _, node, point in sorted(candidates, key=lambda c: c[0]):
        if checker.segment_free(point, goal):
            return node
    return -1


def certify(scenario: Scenario, *, depart_s: float, params: SpaceTimeParams) -> Certificate:
    """Search a certificate that the scenario is solvable from ``depart_s`` within ``params.time_limit_s``."""
    if not (math.isfinite(depart_s) and depart_s >= 0.0):
        raise ValueError(f"depart_s: must be a finite time >= 0, got {depart_s!r}")
    v = scenario.vehicle
    res, dt = params.resolution_m, params.dt_s
    lower = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
    upper = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64)
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    origin = start - np.floor((start - lower) / res + 1e-9) * res
    shape = (np.floor((upper - origin) / res + 1e-9) + 1).astype(np.int64)
    world = build_world(scenario)
    checker = CollisionChecker(world)
    r_safe = v.r_safe_m
    speed_cap = v.max_speed_mps if params.max_speed_mps is None else min(params.max_speed_mps, v.max_speed_mps)
    moves = lattice_moves(res, dt, speed_cap, v.max_pitch_deg)
    move_len = res * np.linalg.norm(moves, axis=1)
    cap = r_safe + float(move_len.max()) + 0.01
    clearance = clearance_field(origin, res, shape, world.kinds, world.params, world.aabbs, cap)
    ny, nz = int(shape[1]), int(shape[2])
    si = np.clip(np.round((start - origin) / res).astype(np.int64), 0, shape - 1)
    start_node = int((si[0] * ny + si[1]) * nz + si[2])
    goal_node = _goal_node(goal, origin, res, shape, clearance, checker, speed_cap * dt, v.max_pitch_deg)
    if goal_node < 0:
        return _failed(CertificateStatus.INVALID)
    horizon = math.ceil(params.time_limit_s / dt)
    motions = [d.motion for d in scenario.dynamic_obstacles]
    obs = positions_enu_m(motions, depart_s + dt * np.arange(horizon + 2))
    radius = np.array([d.radius_m for d in scenario.dynamic_obstacles], dtype=np.float64)
    max_step = np.array([max_speed_mps(m) * dt * (1.0 + 1e-9) + 1e-9 for m in motions], dtype=np.float64)
    if clearance[start_node] < r_safe or any(
        float(np.linalg.norm(start - obs[0, k])) - radius[k] < r_safe for k in range(len(motions))
    ):
        return _failed(CertificateStatus.INVALID)
    dist_goal = distance_to_goal(shape, clearance, r_safe, res, goal_node)
    lattice = (shape, origin, res, moves, move_len, clearance, dist_goal, goal_node, float(move_len.max()))
    geo = checker.geo()
    geo_args = (world.origin_m, world.resolution_m, *geo, np.empty(3), np.empty(3))
    status, states, expansions, final_clear = spacetime_astar(
        lattice, (obs, radius, max_step), geo_args, start_node, goal, r_safe, horizon, params.weight,
        params.max_expansions,
    )  # fmt: skip
    if status != FOUND:
        return _failed(CertificateStatus.BUDGET if status == BUDGET else CertificateStatus.NO_PATH, int(expansions))
    n_cells = int(shape.prod())
    steps, nodes = states // n_cells, states % n_cells
    grid = np.stack([nodes // (ny * nz), (nodes // nz) % ny, nodes % nz], axis=1)
    path = np.vstack([origin + grid * res, goal])
    times = depart_s + dt * np.append(steps, steps[-1] + 1).astype(np.float64)
    path[0] = start
    static, _, _ = min_segment_clearance(np.ascontiguousarray(path), world.kinds, world.params, world.aabbs)
    dynamic = min(_path_dynamic_clearance(path[:-1], steps, obs, radius, max_step), float(final_clear))
    return Certificate(
        status=CertificateStatus.FOUND,
        path_enu_m=path,
        times_s=times,
        expansions=int(expansions),
        min_static_m=float(static),
        min_dynamic_m=float(dynamic) if radius.size else math.inf,
    )
