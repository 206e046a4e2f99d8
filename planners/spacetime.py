"""Space-time certificate of solvability: does a trajectory from start to goal exist that is flyable within
**every** limit of the vehicle (speed, acceleration, course rate from ``max_yaw_rate_dps``, climb angle from
``max_pitch_deg``) and keeps ``r_safe`` from every static and every moving obstacle, knowing the obstacles'
whole future?

An offline search, for benchmark generation (it knows what no avoider knows): weighted A* over states
``(lattice node, velocity, time step)`` (default 0.5 m and 0.5 s, lattice origin at the start point). A velocity
is an integer vector of cells per step; its speed is at most ``max_speed_mps`` and its climb angle within
``max_pitch_deg``; from one step to the next the velocity changes by at most ``max_accel * dt`` and the
horizontal course, along the straight velocity ramp between the two, turns no faster than the yaw-rate limit
(checked exactly: ``|h1 x h2| / (dt min_u |h(u)|^2)``). The search starts at rest at the start point and ends at
rest on a node next to the goal, followed by one step into the goal point and a hover there.

The certificate's trajectory (``Certificate.states``) is that polyline, timed from ``depart_s + dt / 2``,
smoothed by a moving average over ``dt``: its velocity ramps linearly from one step's velocity to the next, so
its acceleration is ``dv / dt <= max_accel``, its speed and climb angle are convex mixtures of feasible ones and
its course rate is the ramp's; it leaves the start at ``depart_s`` exactly and stays within
``a_max dt^2 / 8`` (0.094 m by default) of the polyline at the same time. Every step of the polyline is checked
over its whole duration, conservatively (``planners.spacetime_kernels``), with ``r_safe`` plus that deviation
(statically ``r_safe`` next to a rest, where the smoothed trajectory stays on the segment): a found certificate
is a proof that the smoothed trajectory is flyable and clear; a failure within the time limit or the expansion
budget is only "not certified". The heuristic is the static distance to the goal
(Dijkstra on the lattice) at the top lattice speed, weighted (``weight`` > 1 trades optimality of the arrival
time for speed: any trajectory within the time limit certifies).

The vehicle leaves the start point at ``depart_s`` (simulation time of the scenario's obstacle motions) and must
be at the goal, at rest, before ``depart_s + time_limit_s``.
"""

from __future__ import annotations

import enum
import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planners.apf_kernels import nearest_static
from planners.dynamic import max_speed_mps, positions_enu_m
from planners.scenario import Scenario, VehicleLimits
from planners.spacetime_kernels import BUDGET, FOUND, distance_to_goal, kinodynamic_astar, step_distance
from planners.world import CollisionChecker, build_world
from planners.world_kernels import clearance_field

__all__ = [
    "Certificate",
    "CertificateStatus",
    "SpaceTimeParams",
    "VelocitySet",
    "certify",
    "smoothed_states",
    "velocity_set",
]

Points3 = npt.NDArray[np.float64]


class CertificateStatus(enum.Enum):
    FOUND = "found"
    NO_PATH = "no_path"  # the search space within the time limit is exhausted
    BUDGET = "budget"  # the expansion budget ran out first
    INVALID = "invalid"  # the start point itself is not clear at departure, or no node can step into the goal


@dataclass(frozen=True, kw_only=True)
class SpaceTimeParams:
    """Lattice and budget of the certifier."""

    time_limit_s: float
    resolution_m: float = 0.5
    dt_s: float = 0.5
    weight: float = 2.0
    max_expansions: int = 1_000_000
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


def smoothed_states(
    path_enu_m: Points3, times_s: npt.NDArray[np.float64], t_s: npt.NDArray[np.float64], window_s: float
) -> tuple[Points3, Points3]:
    """Positions and velocities at ``t_s`` of the polyline ``path_enu_m`` (at rest before its first and after its
    last point, linear between its points at ``times_s``) averaged over a moving window of ``window_s``
    (centred): ``x_s(t) = (F(t + w/2) - F(t - w/2)) / w`` with ``F`` the exact antiderivative of the polyline."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    times = np.asarray(times_s, dtype=np.float64)
    path = np.asarray(path_enu_m, dtype=np.float64)
    seg_t = np.diff(times)
    vel = np.diff(path, axis=0) / seg_t[:, None]
    cumulative = np.vstack([np.zeros(3), np.cumsum(path[:-1] * seg_t[:, None] + 0.5 * vel * seg_t[:, None] ** 2, 0)])

    def antiderivative(tau: npt.NDArray[np.float64]) -> Points3:
        out = np.empty((len(tau), 3))
        before, after = tau <= times[0], tau >= times[-1]
        inside = ~(before | after)
        out[before] = path[0] * (tau[before] - times[0])[:, None]
        out[after] = cumulative[-1] + path[-1] * (tau[after] - times[-1])[:, None]
        k = np.clip(np.searchsorted(times, tau[inside], side="right") - 1, 0, len(seg_t) - 1)
        u = (tau[inside] - times[k])[:, None]
        out[inside] = cumulative[k] + path[k] * u + 0.5 * vel[k] * u**2
        return out

    def position(tau: npt.NDArray[np.float64]) -> Points3:
        return np.stack([np.interp(tau, times, path[:, a]) for a in range(3)], axis=1)

    h = 0.5 * window_s
    pos = (antiderivative(t + h) - antiderivative(t - h)) / window_s
    return pos, (position(t + h) - position(t - h)) / window_s


@dataclass(frozen=True, kw_only=True)
class Certificate:
    """The search's outcome; for ``FOUND`` the polyline (``path_enu_m`` at ``times_s``, goal last) whose smoothed
    trajectory (``states``) is the flyable certificate, and its clearances."""

    status: CertificateStatus
    path_enu_m: Points3
    times_s: npt.NDArray[np.float64]
    expansions: int
    min_static_m: float  # the smoothed trajectory's surface distance to the static obstacles (10 ms samples)
    min_dynamic_m: float  # ... and to the movers' true surfaces (the proof: the conservative checks)
    depart_s: float = math.nan
    window_s: float = math.nan  # the smoothing window (the lattice's dt)
    limits: dict[str, float] = field(default_factory=dict)  # measured maxima of the smoothed trajectory

    @property
    def found(self) -> bool:
        return self.status is CertificateStatus.FOUND

    @property
    def arrival_s(self) -> float:
        """When the smoothed trajectory is at rest at the goal (``inf`` when not found)."""
        return float(self.times_s[-1] + 0.5 * self.window_s) if self.found else math.inf

    @property
    def duration_s(self) -> float:
        """Time from departure to arrival at the goal (``inf`` when not found)."""
        return self.arrival_s - self.depart_s if self.found else math.inf

    @property
    def min_clearance_m(self) -> float:
        return min(self.min_static_m, self.min_dynamic_m)

    def states(self, t_s: npt.NDArray[np.float64]) -> tuple[Points3, Points3]:
        """Positions and velocities (ENU) of the certified trajectory at simulation times ``t_s``."""
        if not self.found:
            raise ValueError("status: a certificate that was not found has no trajectory")
        return smoothed_states(self.path_enu_m, self.times_s, np.asarray(t_s, dtype=np.float64), self.window_s)


@dataclass(frozen=True, kw_only=True)
class VelocitySet:
    """Lattice velocities (cells per step) and, for each, the indices of those the next step may take."""

    cells: npt.NDArray[np.int64]  # (V, 3)
    successors: npt.NDArray[np.int64]  # (V, S), -1 padded
    zero: int


def _course_rate_ok(h1: npt.NDArray[np.float64], h2: npt.NDArray[np.float64], max_turn: float) -> bool:
    """Does the straight ramp from horizontal velocity ``h1`` to ``h2`` turn by at most ``max_turn`` (rad per
    step) per step at every instant? The course rate is ``|h1 x h2| / |h(u)|^2`` per unit of ramp."""
    n1, n2 = float(h1 @ h1), float(h2 @ h2)
    if n1 < 1e-12 or n2 < 1e-12:
        return True  # from or to rest: the course is constant along the ramp
    cross = abs(float(h1[0] * h2[1] - h1[1] * h2[0]))
    d = h2 - h1
    dd = float(d @ d)
    if dd < 1e-12:
        return True
    u = -float(h1 @ d) / dd
    low = n1 - float(h1 @ d) ** 2 / dd if 0.0 < u < 1.0 else min(n1, n2)
    if low < 1e-12:
        return False  # a reversal through zero speed
    return cross / low <= max_turn + 1e-9


def velocity_set(
    vehicle: VehicleLimits, resolution_m: float, dt_s: float, max_speed: float | None = None
) -> VelocitySet:
    """The lattice velocities within the speed (``max_speed`` or the vehicle's) and climb limits, and their
    successors within the acceleration (``|dv| <= a_max dt``) and course-rate limits."""
    top = vehicle.max_speed_mps if max_speed is None else min(max_speed, vehicle.max_speed_mps)
    unit = resolution_m / dt_s  # m/s per cell per step
    reach = math.floor(top / unit + 1e-9)
    tan_pitch = math.tan(math.radians(vehicle.max_pitch_deg)) if vehicle.max_pitch_deg < 90.0 else math.inf
    cells = [
        v
        for v in itertools.product(range(-reach, reach + 1), repeat=3)
        if unit * math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) <= top + 1e-9
        and abs(v[2]) <= tan_pitch * math.hypot(v[0], v[1]) + 1e-9
    ]
    change = vehicle.max_accel_mps2 * dt_s / unit  # the largest velocity change per step, in cells
    if change < 1.0:
        raise ValueError(
            f"dt_s: {dt_s:g} s is too short for a {resolution_m:g} m lattice at {vehicle.max_accel_mps2:g} m/s^2 "
            f"(the smallest velocity change needs dt >= {math.sqrt(resolution_m / vehicle.max_accel_mps2):.3f} s)"
        )
    span = math.floor(change + 1e-9)
    deltas = [
        d for d in itertools.product(range(-span, span + 1), repeat=3) if math.sqrt(sum(x * x for x in d)) <= change
    ]
    index = {v: i for i, v in enumerate(cells)}
    max_turn = math.radians(vehicle.max_yaw_rate_dps) * dt_s
    successors = []
    for v in cells:
        h1 = np.array(v[:2], dtype=np.float64)
        row = []
        for d in deltas:
            w = (v[0] + d[0], v[1] + d[1], v[2] + d[2])
            if w in index and _course_rate_ok(h1, np.array(w[:2], dtype=np.float64), max_turn):
                row.append(index[w])
        successors.append(row)
    width = max(len(r) for r in successors)
    table = np.full((len(cells), width), -1, dtype=np.int64)
    for i, row in enumerate(successors):
        table[i, : len(row)] = row
    return VelocitySet(cells=np.array(cells, dtype=np.int64), successors=table, zero=index[(0, 0, 0)])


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
    path: Points3, first_sample: int, obs: np.ndarray, radius: np.ndarray, max_sub: np.ndarray
) -> float:
    """Conservative surface distance of the polyline (one step per node, two half steps each) to the movers."""
    best = math.inf
    for q in range(len(path) - 1):
        a, b = path[q], path[q + 1]
        m = 0.5 * (a + b)
        for j, (p0, p1) in enumerate(((a, m), (m, b))):
            n = first_sample + 2 * q + j
            for k in range(radius.shape[0]):
                d = step_distance(p0[0], p0[1], p0[2], p1[0], p1[1], p1[2], obs, obs[1:], n, k, max_sub) - radius[k]
                best = min(best, float(d))
    return best


def _goal_node(
    goal: Points3,
    origin: Points3,
    res: float,
    shape: npt.NDArray[np.int64],
    clearance: npt.NDArray[np.float64],
    checker: CollisionChecker,
    r_need: float,
    reach_m: float,
    max_pitch_deg: float,
) -> int:
    """The lattice node nearest the goal point from which one step from rest to rest (within ``reach_m``, the
    acceleration limit, and the pitch limit) reaches it with a statically free segment; -1 when there is none."""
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
            or clearance[node] < r_need
            or abs(gap[2]) > tan_pitch * math.hypot(gap[0], gap[1]) + 1e-9
        ):
            continue
        candidates.append((distance, node, point))
    for _, node, point in sorted(candidates, key=lambda c: c[0]):
        if checker.path_clearance(np.stack([point, goal]))[0] >= checker.r_safe_m:  # from rest to rest
            return node
    return -1


def _measured_limits(cert: Certificate, step_s: float = 0.01) -> dict[str, float]:
    """Speed, acceleration, course rate and climb angle maxima of the smoothed trajectory, sampled every
    ``step_s`` (the figures the manifest records beside the vehicle's limits)."""
    t = np.arange(cert.depart_s, cert.arrival_s + step_s, step_s)
    _, vel = cert.states(t)
    speed = np.linalg.norm(vel, axis=1)
    accel = np.linalg.norm(np.diff(vel, axis=0), axis=1) / step_s
    horizontal = np.hypot(vel[:, 0], vel[:, 1])
    moving = horizontal > 0.05
    pitch = np.degrees(np.arctan2(np.abs(vel[moving, 2]), horizontal[moving])) if moving.any() else np.zeros(1)
    both = moving[1:] & moving[:-1]
    course = np.arctan2(vel[:, 1], vel[:, 0])
    turn = np.abs((np.diff(course) + math.pi) % (2 * math.pi) - math.pi)[both] / step_s
    return {
        "max_speed_mps": round(float(speed.max()), 3),
        "max_accel_mps2": round(float(accel.max()), 3),
        "max_course_rate_dps": round(float(np.degrees(turn.max())) if turn.size else 0.0, 2),
        "max_pitch_deg": round(float(pitch.max()), 2),
    }


def certify(scenario: Scenario, *, depart_s: float, params: SpaceTimeParams) -> Certificate:
    """Search a certificate that the scenario is solvable from ``depart_s`` within ``params.time_limit_s``."""
    if not (math.isfinite(depart_s) and depart_s >= 0.0):
        raise ValueError(f"depart_s: must be a finite time >= 0, got {depart_s!r}")
    v = scenario.vehicle
    res, dt = params.resolution_m, params.dt_s
    half = 0.5 * dt
    velocities = velocity_set(v, res, dt, params.max_speed_mps)
    vel_len = res * np.linalg.norm(velocities.cells, axis=1)
    deviation = v.max_accel_mps2 * dt * dt / 8.0  # smoothed trajectory vs polyline, at most
    r_need = v.r_safe_m + deviation
    lower = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
    upper = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64)
    start = np.asarray(scenario.start_enu_m, dtype=np.float64)
    goal = np.asarray(scenario.goal_enu_m, dtype=np.float64)
    origin = start - np.floor((start - lower) / res + 1e-9) * res
    shape = (np.floor((upper - origin) / res + 1e-9) + 1).astype(np.int64)
    world = build_world(scenario)
    checker = CollisionChecker(world)
    longest = float(vel_len.max())
    cap = r_need + longest + 0.01
    clearance = clearance_field(origin, res, shape, world.kinds, world.params, world.aabbs, cap)
    ny, nz = int(shape[1]), int(shape[2])
    si = np.clip(np.round((start - origin) / res).astype(np.int64), 0, shape - 1)
    start_node = int((si[0] * ny + si[1]) * nz + si[2])
    reach = min(v.max_accel_mps2 * dt * dt, longest)  # from rest to rest in one step: |gap| / dt <= a dt
    goal_node = _goal_node(goal, origin, res, shape, clearance, checker, r_need, reach, v.max_pitch_deg)
    if goal_node < 0:
        return _failed(CertificateStatus.INVALID)
    horizon = math.floor(params.time_limit_s / dt + 1e-9) - 2  # the last node, then the goal step and a half
    if horizon < 1:
        return _failed(CertificateStatus.NO_PATH)
    motions = [d.motion for d in scenario.dynamic_obstacles]
    obs = positions_enu_m(motions, depart_s + half * np.arange(2 * horizon + 6))
    radius = np.array([d.radius_m for d in scenario.dynamic_obstacles], dtype=np.float64)
    max_sub = np.array([max_speed_mps(m) * half * (1.0 + 1e-9) + 1e-9 for m in motions], dtype=np.float64)
    waiting = _path_dynamic_clearance(np.stack([start, start]), 0, obs, radius, max_sub) if motions else math.inf
    if clearance[start_node] < v.r_safe_m or waiting < r_need:  # the first half step: at rest at the start
        return _failed(CertificateStatus.INVALID)
    dist_goal = distance_to_goal(shape, clearance, r_need, res, goal_node)
    lattice = (shape, origin, res, clearance, dist_goal, goal_node, longest)
    moves = (velocities.cells, vel_len, velocities.successors, velocities.zero)
    geo = checker.geo()
    geo_args = (world.origin_m, world.resolution_m, *geo, np.empty(3), np.empty(3))
    status, states, expansions, _ = kinodynamic_astar(
        lattice, moves, (obs, radius, max_sub), geo_args, start_node, goal, v.r_safe_m, r_need, horizon, params.weight,
        params.max_expansions,
    )  # fmt: skip
    if status != FOUND:
        return _failed(CertificateStatus.BUDGET if status == BUDGET else CertificateStatus.NO_PATH, int(expansions))
    n_cells = int(shape.prod())
    nodes = states % n_cells
    steps = states // n_cells // velocities.cells.shape[0]
    grid = np.stack([nodes // (ny * nz), (nodes // nz) % ny, nodes % nz], axis=1)
    path = np.vstack([origin + grid * res, goal])
    times = depart_s + half + dt * np.append(steps, steps[-1] + 1).astype(np.float64)
    path[0] = start
    found = Certificate(
        status=CertificateStatus.FOUND,
        path_enu_m=path,
        times_s=times,
        expansions=int(expansions),
        min_static_m=math.nan,
        min_dynamic_m=math.nan,
        depart_s=depart_s,
        window_s=dt,
    )
    static, dynamic = _sampled_clearance(found, scenario, world.kinds, world.params)
    fields = {**found.__dict__, "min_static_m": static, "min_dynamic_m": dynamic, "limits": _measured_limits(found)}
    return Certificate(**fields)


def _sampled_clearance(
    cert: Certificate, scenario: Scenario, kinds: npt.NDArray[np.int64], params: npt.NDArray[np.float64]
) -> tuple[float, float]:
    """Surface distances of the smoothed trajectory, every 10 ms from departure to arrival: to the static
    obstacles (exact) and to the movers' true centres (``inf`` without them)."""
    t = np.arange(cert.depart_s, cert.arrival_s + 0.01, 0.01)
    pos, _ = cert.states(t)
    static = min(
        (nearest_static(float(p[0]), float(p[1]), float(p[2]), kinds, params)[0] for p in pos), default=math.inf
    )
    movers = scenario.dynamic_obstacles
    if not movers:
        return float(static), math.inf
    centres = positions_enu_m([d.motion for d in movers], t)
    radii = np.array([d.radius_m for d in movers], dtype=np.float64)
    return float(static), float((np.linalg.norm(centres - pos[:, None, :], axis=2) - radii).min())
