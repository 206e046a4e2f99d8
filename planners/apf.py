"""The APF avoider: the paper's improved artificial potential field (Sec. 5) as a pure, deterministic step.

``step(state, own, tracks, world, params, t_s) -> StepResult`` turns the vehicle's own state, the moving tracks
it knows of (from ADS-B) and the static world into one velocity command inside every limit of the vehicle, plus
the state machine's events and, when it wants one, a re-plan request. No I/O, no clock: time is an argument
(STYLE rule 6); the caller runs the re-plan (``planners.apf_replan.replan``) and reports back with
``replanned``. Local ENU metres, m/s, seconds; headings clockwise from north (NED yaw).

The field (``planners.apf_field``): the paper's terms read per term (NOTES on eq. 30), attraction saturated,
a carrot on the global path, an exponential moving average of the force (eq. 31 as an EMA, time constant
``filter_tau_s`` so that it does not depend on the rate), static obstacles in a thin band only, and repulsion
from each track's **closest-approach point** within ``horizon_s`` (``repulsion="velocity"``; ``"position"`` is
the paper's literal form, ``"none"`` pure pursuit of the path).

Force to command: the direction of the filtered force at a speed scheduled for the path's corners and the goal
(braking with ``brake_frac`` of the acceleration limit; cruising at ``hurry_frac`` of the max speed while a fast
track seen turning is near, ``planners.apf_reach``), then a safety shield (``planners.apf_shield``) and the
limit shaping of ``planners.apf_kernels.shape_velocity`` (speed, acceleration, course rate from
``max_yaw_rate_dps``, climb angle from ``max_pitch_deg``, each with a margin), so the simulator never clips.

State machine (modes): TRACK (no threat) <-> AVOID (a track repels or the shield steps in; 2 s hysteresis);
STUCK (little arc progress, or oscillation across the path) and blocked (a track sits on the path ahead when we
get there) ask for a re-plan from the predicted position with those tracks as inflated spheres (REPLAN: brake
while it runs), at most one per ``replan_interval_s`` and ``replan_per_minute`` (a re-plan whose path has been
followed for ``replan_refund_m`` no longer counts); HOLD at the stopping point when
the re-plan fails (retried every ``hold_retry_s``), when the re-plan budget is spent, or while the own state is
older than ``stale_after_s``; DONE within ``goal_accept_m`` of the goal below ``done_speed_mps``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
import numpy.typing as npt

from planners.apf_field import (
    Guide,
    attraction,
    blocking_tracks,
    make_guide,
    norm3,
    repulsion_position,
    repulsion_velocity,
    row_norms,
)
from planners.apf_kernels import band_force, nearest_static, shape
from planners.apf_reach import TurnMemory, reach_growth, update_turns
from planners.apf_shield import ShieldLimits, shield
from planners.geometry import pack_obstacles
from planners.scenario import Scenario, VehicleLimits

__all__ = [
    "ApfCommand",
    "ApfEvent",
    "ApfMode",
    "ApfParams",
    "ApfState",
    "ApfWorld",
    "OwnState",
    "ReplanRequest",
    "StepResult",
    "Tracks",
    "WantFilter",
    "initial_state",
    "replanned",
    "step",
]

Vec = npt.NDArray[np.float64]


class ApfMode(Enum):
    TRACK = "track"
    AVOID = "avoid"
    STUCK = "stuck"
    REPLAN = "replan"
    HOLD = "hold"
    DONE = "done"


_REPULSIONS = ("velocity", "position", "none")


@dataclass(frozen=True, kw_only=True)
class ApfParams:
    """Gains, ranges and timers of the avoider (SI units; see the module docstring)."""

    repulsion: str = "velocity"
    shield_dynamic: bool = True
    shield_static: bool = True
    shield_follow: bool = True  # the static check may also brake along the path (planners.apf_follow)
    replan: bool = True
    eta_goal: float = 0.1
    eta_path: float = 1.5
    eta_rep: float = 5.0
    eta_static: float = 0.002
    d0_m: float = 1.5
    d1_m: float = 3.0
    horizon_s: float = 3.0
    carrot_min_m: float = 1.0
    carrot_time_s: float = 0.5
    tangent_m: float = 0.1
    tangent_time_s: float = 0.15
    filter_tau_s: float = 0.072
    static_band_m: float = 0.1
    corner_tolerance_m: float = 0.1
    dyn_margin_m: float = 0.15
    sigma0_m: float = 0.05
    sigma_growth: float = 0.5
    report_age_s: float = 0.5  # a track older than this missed a report (dropout): ...
    stale_growth: float = 0.5  # ... its uncertainty grows faster by this times its speed per second beyond it
    report_lag_s: float = 0.0  # age a report has beyond its tslc (whole seconds, rounded down): extrapolated ...
    lag_inflate_s: float = 0.0  # ... or covered: the track's uncertainty grows by its speed times this
    turn_grow: float = 0.0  # the shield's tube of a track seen turning grows faster by this times its speed ...
    reach_cap_s: float = 1.0  # ... (every tube grows only this long when turn_grow > 0; planners.apf_reach)
    turn_rate_lo_dps: float = 25.0  # a track turning at most this counts as flying straight ...
    turn_rate_hi_dps: float = 60.0  # ... and at this or more as turning (linear between)
    turn_decay_s: float = 3.0  # an observed turn rate decays with this time constant
    shield_latest: bool = False  # no candidate safe: the shield takes the one that enters a tube latest
    hurry_frac: float = 0.7  # this fraction of max speed (if above cruise) is flown while a track seen turning, ...
    hurry_track_mps: float = 1.0  # ... this fast, is within ...
    hurry_range_m: float = 8.0  # ... this of the vehicle (surface distance; hurry_frac 0: never), and no solid
    hurry_static_m: float = 0.0  # ... nearer than r_safe + this (0: anywhere)
    threat_hold_s: float = 2.0
    follow_tol_mps: float = 0.25  # the command counts as the vehicle's velocity while within this of it
    stale_after_s: float = 0.5
    goal_accept_m: float = 0.25
    done_speed_mps: float = 0.2
    speed_frac: float = 0.95
    accel_frac: float = 0.85
    yaw_frac: float = 0.85
    pitch_frac: float = 0.9
    brake_frac: float = 0.5
    goal_gain: float = 1.5
    shield_dt_s: float = 0.1
    shield_hold_s: float = 0.1
    calm_offset_m: float = 0.3
    calm_brake: bool = True  # path following skips the static check only a stop beyond r_safe
    shield_horizon_s: float = 2.0
    static_tolerance_m: float = 0.04
    static_lag_s: float = 0.2  # the vehicle's lag behind a command, counted on steps that close on a solid
    stuck_window_s: float = 3.0
    stuck_progress_m: float = 0.5
    osc_window_s: float = 4.0
    osc_swing_m: float = 0.15
    osc_extrema: int = 5
    blocked_ahead_m: float = 20.0  # 10: blockers 15 m ahead were seen 3.5 s after the follow start (T6)
    blocked_ahead_s: float = 5.0
    blocked_window_s: float = 1.0
    blocked_period_s: float = 0.25
    blocking_max_speed_mps: float = 0.6
    overtake_cos: float = 0.7  # a track heading within 45 deg of the path ...
    overtake_frac: float = 0.8  # ... slower than this fraction of cruise along it blocks (we would follow it)
    slow_mps: float = 0.3
    replan_interval_s: float = 1.0
    replan_per_minute: int = 5
    replan_clearance_m: float = 0.05  # re-planned paths keep r_safe + this where they can (apf_replan)
    replan_refund_m: float = 3.0  # a re-plan whose path was followed this far no longer counts (0: never)
    replan_lead_s: float = 0.2
    replan_inflate_s: float = 2.0
    replan_inflate_cap_m: float = 3.0
    replan_near_m: float = 5.0
    hold_retry_s: float = 1.0

    def __post_init__(self) -> None:
        if self.repulsion not in _REPULSIONS:
            raise ValueError(f"repulsion: must be one of {', '.join(_REPULSIONS)}, got {self.repulsion!r}")
        for name in ("shield_dynamic", "shield_static", "shield_follow", "calm_brake", "replan", "shield_latest"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: must be true or false, got {getattr(self, name)!r}")
        non_negative = (
            "eta_goal", "eta_path", "eta_rep", "eta_static", "dyn_margin_m", "sigma0_m", "sigma_growth",
            "report_age_s", "stale_growth", "report_lag_s", "lag_inflate_s", "static_lag_s", "turn_grow",
            "turn_rate_lo_dps", "hurry_track_mps", "hurry_range_m", "hurry_static_m",
        )  # fmt: skip
        for name in (*non_negative, "threat_hold_s", "static_tolerance_m", "replan_lead_s", "replan_inflate_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
        positive = (
            "d0_m", "d1_m", "horizon_s", "carrot_min_m", "tangent_m", "filter_tau_s", "static_band_m",
            "corner_tolerance_m", "stale_after_s", "goal_accept_m", "done_speed_mps", "goal_gain", "shield_dt_s",
            "shield_horizon_s", "stuck_window_s", "stuck_progress_m", "osc_window_s", "osc_swing_m",
            "blocked_ahead_m", "blocked_ahead_s", "blocked_window_s", "blocked_period_s", "slow_mps",
            "blocking_max_speed_mps", "overtake_cos", "overtake_frac",
            "replan_interval_s",
            "replan_inflate_cap_m", "replan_near_m", "hold_retry_s", "carrot_time_s", "shield_hold_s", "calm_offset_m",
            "tangent_time_s", "follow_tol_mps", "reach_cap_s", "turn_decay_s",
        )  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        if not 0.0 <= self.hurry_frac <= 1.0:
            raise ValueError(f"hurry_frac: must be in [0, 1], got {self.hurry_frac!r}")
        if not self.turn_rate_hi_dps > self.turn_rate_lo_dps:
            lo, hi = self.turn_rate_lo_dps, self.turn_rate_hi_dps
            raise ValueError(f"turn_rate_hi_dps: must be > turn_rate_lo_dps ({lo!r}), got {hi!r}")
        for name in ("speed_frac", "accel_frac", "yaw_frac", "pitch_frac", "brake_frac"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name}: must be in (0, 1], got {value!r}")
        for name in ("replan_refund_m", "replan_clearance_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {getattr(self, name)!r}")
        for name in ("osc_extrema", "replan_per_minute"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ValueError(f"{name}: must be an integer >= 1, got {getattr(self, name)!r}")


@dataclass(frozen=True, kw_only=True, eq=False)
class ApfWorld:
    """The static world and the vehicle: packed obstacles, the bounds (the geofence) and the limits."""

    kinds: npt.NDArray[np.int64]
    params: Vec
    aabbs: Vec
    lower_enu_m: Vec
    upper_enu_m: Vec
    vehicle: VehicleLimits

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ApfWorld:
        kinds, params, aabbs = pack_obstacles(scenario.obstacles)
        return cls(
            kinds=kinds,
            params=params,
            aabbs=aabbs,
            lower_enu_m=np.asarray(scenario.bounds.min_enu_m, dtype=np.float64),
            upper_enu_m=np.asarray(scenario.bounds.max_enu_m, dtype=np.float64),
            vehicle=scenario.vehicle,
        )

    def near(self, p: Vec, radius_m: float) -> tuple[npt.NDArray[np.int64], Vec]:
        """The obstacles whose bounding box is within ``radius_m`` of ``p`` (a broad phase for the shield)."""
        gap = np.maximum(np.maximum(self.aabbs[:, :3] - p, p - self.aabbs[:, 3:]), 0.0)
        keep = np.einsum("ij,ij->i", gap, gap) <= radius_m * radius_m
        return np.ascontiguousarray(self.kinds[keep]), np.ascontiguousarray(self.params[keep])


@dataclass(frozen=True, kw_only=True, eq=False)
class OwnState:
    """The vehicle's own position and velocity (ENU) as measured at ``t_s``."""

    pos_enu_m: Vec
    vel_enu_mps: Vec
    t_s: float


@dataclass(frozen=True, kw_only=True, eq=False)
class Tracks:
    """Moving obstacles: ``pos_enu_m`` (N, 3) valid at ``t_s`` (N,), ``vel_enu_mps`` (N, 3), ``radius_m`` (N,)."""

    ids: tuple[str, ...]
    pos_enu_m: Vec
    vel_enu_mps: Vec
    radius_m: Vec
    t_s: Vec

    @classmethod
    def empty(cls) -> Tracks:
        return cls(
            ids=(), pos_enu_m=np.zeros((0, 3)), vel_enu_mps=np.zeros((0, 3)), radius_m=np.zeros(0), t_s=np.zeros(0)
        )

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True, kw_only=True, eq=False)
class ApfCommand:
    """One setpoint: position and velocity feed-forward (ENU), heading clockwise from north."""

    pos_enu_m: Vec
    vel_enu_mps: Vec
    heading_rad: float


@dataclass(frozen=True, kw_only=True)
class ApfEvent:
    t_s: float
    kind: str  # mode, stuck, oscillation, blocked, replan_request, replan_ok, replan_failed, hold, done, shield
    detail: str = ""


@dataclass(frozen=True, kw_only=True, eq=False)
class ReplanRequest:
    """Plan again from ``start_enu_m`` to the goal around the static world plus ``spheres`` (K, 4: x, y, z, r)."""

    start_enu_m: Vec
    goal_enu_m: Vec
    spheres: Vec
    reason: str
    core_spheres: Vec = field(default_factory=lambda: np.zeros((0, 4)))  # the same tracks, not inflated
    resume_enu_m: Vec = field(default_factory=lambda: np.zeros((0, 3)))  # the rest of the current path, from here
    clearance_m: float = 0.0  # try first with r_safe widened by this (``planners.apf_replan.replan``)


@dataclass(frozen=True, kw_only=True, eq=False)
class ApfState:
    """Everything the avoider remembers between steps (immutable; ``step`` returns a new one)."""

    guide: Guide
    mode: ApfMode = ApfMode.TRACK
    t_s: float = math.nan
    s_m: float = 0.0
    force: Vec = field(default_factory=lambda: np.zeros(3))
    v_cmd: Vec = field(default_factory=lambda: np.zeros(3))
    p_ref: Vec = field(default_factory=lambda: np.zeros(3))
    heading_rad: float = 0.0
    hold_pos: Vec | None = None
    hold_reason: str = ""
    hold_since_s: float = math.nan
    threat_until_s: float = -math.inf
    history: tuple[tuple[float, float, float], ...] = ()
    path_since_s: float = math.nan
    replan_times: tuple[float, ...] = ()
    replan_refunded: tuple[float, ...] = ()  # re-plans whose path was followed (``_refund``): off the budget
    shield_side: int = 0
    shield_velocity: Vec | None = None  # the shield's last escape (while it intervenes)
    path_version: int = 0
    shield_interventions: int = 0
    blocked_checked_s: float = -math.inf
    near_cache: tuple[Vec, float, npt.NDArray[np.int64], Vec] | None = None
    turns: TurnMemory | None = None  # each track's observed turn rate (planners.apf_reach), when turn_grow > 0


@dataclass(frozen=True, kw_only=True, eq=False)
class StepResult:
    command: ApfCommand
    state: ApfState
    events: tuple[ApfEvent, ...]
    replan: ReplanRequest | None = None


def initial_state(path_enu_m: Vec, vehicle: VehicleLimits, params: ApfParams | None = None) -> ApfState:
    """The state before the first step, following ``path_enu_m`` (the plan's flyable path)."""
    p = params or ApfParams()
    guide = make_guide(path_enu_m, math.radians(vehicle.max_yaw_rate_dps) * p.yaw_frac, p.corner_tolerance_m)
    return ApfState(guide=guide, p_ref=np.asarray(guide.points_enu_m[0], dtype=np.float64).copy())


def replanned(
    state: ApfState, path_enu_m: Vec | None, t_s: float, params: ApfParams | None = None
) -> tuple[ApfState, tuple[ApfEvent, ...]]:
    """Report the outcome of a re-plan: a new path (followed from its start) or ``None`` (failure: HOLD, retried
    every ``hold_retry_s``)."""
    p = params or ApfParams()
    if path_enu_m is None or len(path_enu_m) < 2:
        held = _enter_hold(state, t_s, "replan failed")
        return held, (ApfEvent(t_s=t_s, kind="replan_failed"), *_mode_events(state, held, t_s))
    guide = make_guide(path_enu_m, state.guide.yaw_rate_rad_s, p.corner_tolerance_m)
    new = replace(
        state,
        guide=guide,
        mode=ApfMode.TRACK,
        s_m=0.0,
        history=(),
        path_since_s=t_s,
        hold_pos=None,
        hold_reason="",
        hold_since_s=math.nan,
        path_version=state.path_version + 1,
    )
    return new, (ApfEvent(t_s=t_s, kind="replan_ok", detail=f"{guide.length_m:.1f} m"), *_mode_events(state, new, t_s))


# -- helpers ------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class _Limits:
    """The vehicle's limits reduced by the avoider's margins: what every command keeps to."""

    max_speed_mps: float
    cruise_mps: float
    accel_mps2: float
    yaw_rate_rad_s: float
    slope: float
    brake_mps2: float


def _limits(vehicle: VehicleLimits, p: ApfParams) -> _Limits:
    max_speed = vehicle.max_speed_mps * p.speed_frac
    slope = math.tan(math.radians(vehicle.max_pitch_deg)) * p.pitch_frac if vehicle.max_pitch_deg < 90.0 else 1e9
    return _Limits(
        max_speed_mps=max_speed,
        cruise_mps=min(vehicle.cruise_speed_mps, max_speed),
        accel_mps2=vehicle.max_accel_mps2 * p.accel_frac,
        yaw_rate_rad_s=math.radians(vehicle.max_yaw_rate_dps) * p.yaw_frac,
        slope=slope,
        brake_mps2=vehicle.max_accel_mps2 * p.brake_frac,
    )


def _unit(v: Vec) -> Vec:
    norm = norm3(v)
    return v / norm if norm > 1e-12 else np.zeros(3)


def _mode_events(before: ApfState, after: ApfState, t_s: float) -> tuple[ApfEvent, ...]:
    if before.mode == after.mode:
        return ()
    return (ApfEvent(t_s=t_s, kind="mode", detail=f"{before.mode.value}->{after.mode.value}"),)


def _enter_hold(state: ApfState, t_s: float, reason: str) -> ApfState:
    since = state.hold_since_s if state.mode == ApfMode.HOLD and math.isfinite(state.hold_since_s) else t_s
    return replace(state, mode=ApfMode.HOLD, hold_reason=reason, hold_since_s=since)


def _setpoint(world: ApfWorld, pos: Vec) -> Vec:
    """Clamp a position setpoint into the region the vehicle accepts unchanged (the bounds, the ceiling lowered by
    ``min(r_safe, 0.5)``, as PX4's and the simulator's geofence clamp)."""
    top = min(world.vehicle.r_safe_m, 0.5) + 0.02
    high = np.maximum(world.upper_enu_m - np.array([0.02, 0.02, top]), world.lower_enu_m)
    return np.clip(pos, world.lower_enu_m + 0.02, high)


def _heading(v: Vec, previous: float) -> float:
    return math.atan2(float(v[0]), float(v[1])) if math.hypot(float(v[0]), float(v[1])) >= 0.3 else previous


def _command(state: ApfState, world: ApfWorld, p: Vec, v_cmd: Vec, lead_s: float) -> tuple[ApfCommand, ApfState]:
    heading = _heading(v_cmd, state.heading_rad)
    stopped = norm3(v_cmd) < 1e-3 and state.hold_pos is not None
    pos = state.hold_pos if stopped and state.hold_pos is not None else p + v_cmd * lead_s
    command = ApfCommand(pos_enu_m=_setpoint(world, pos), vel_enu_mps=v_cmd, heading_rad=heading)
    return command, replace(state, v_cmd=v_cmd, heading_rad=heading)


def _brake(
    state: ApfState, world: ApfWorld, p: Vec, v_prev: Vec, dt: float, lim: _Limits
) -> tuple[ApfCommand, ApfState]:
    """Decelerate along the current velocity (course and climb angle kept) and hold where it stops."""
    speed = norm3(v_prev)
    v_new = v_prev * max(0.0, 1.0 - lim.accel_mps2 * dt / speed) if speed > 1e-3 else np.zeros(3)
    if norm3(v_new) < 1e-3:
        v_new = np.zeros(3)
        if state.hold_pos is None:
            state = replace(state, hold_pos=p.copy())
    return _command(state, world, p, v_new, 0.5 * dt)


@dataclass(frozen=True, kw_only=True, eq=False)
class _Seen:
    """The tracks as the avoider sees them now: predicted positions and the distances they must be kept at."""

    pos: Vec
    vel: Vec
    sigma: Vec
    radius: Vec


def _seen(tracks: Tracks, t_s: float, p: ApfParams) -> _Seen:
    if len(tracks) == 0:
        return _Seen(pos=np.zeros((0, 3)), vel=np.zeros((0, 3)), sigma=np.zeros(0), radius=np.zeros(0))
    age = np.maximum(t_s - tracks.t_s, 0.0) + p.report_lag_s
    vel = np.asarray(tracks.vel_enu_mps, dtype=np.float64)
    pos = np.asarray(tracks.pos_enu_m, dtype=np.float64) + vel * age[:, None]
    speed = row_norms(vel)
    sigma = p.sigma0_m + p.sigma_growth * speed * age + p.stale_growth * speed * np.maximum(age - p.report_age_s, 0.0)
    sigma = sigma + speed * p.lag_inflate_s
    return _Seen(pos=pos, vel=vel, sigma=sigma, radius=np.asarray(tracks.radius_m, dtype=np.float64))


def _history(
    state: ApfState, t_s: float, s_m: float, lateral_m: float, p: ApfParams
) -> tuple[tuple[float, float, float], ...]:
    hist = state.history
    if hist and t_s - hist[-1][0] < 0.1 - 1e-9:
        return hist
    keep = max(p.stuck_window_s, p.osc_window_s) + 0.5
    return (*(h for h in hist if t_s - h[0] <= keep), (t_s, s_m, lateral_m))


def _stuck(hist: tuple[tuple[float, float, float], ...], t_s: float, s_m: float, p: ApfParams) -> bool:
    old = [h for h in hist if h[0] <= t_s - p.stuck_window_s + 1e-9]
    return bool(old) and s_m - old[-1][1] < p.stuck_progress_m


def _oscillating(hist: tuple[tuple[float, float, float], ...], t_s: float, p: ApfParams) -> bool:
    """Zig-zag count: turning points of the lateral offset that reverse by at least ``osc_swing_m``."""
    values = [h[2] for h in hist if h[0] >= t_s - p.osc_window_s - 1e-9]
    extrema, direction = 0, 0
    pivot = values[0] if values else 0.0
    for value in values[1:]:
        if direction >= 0 and value <= pivot - p.osc_swing_m:
            extrema += direction > 0
            direction, pivot = -1, value
        elif direction <= 0 and value >= pivot + p.osc_swing_m:
            extrema += direction < 0
            direction, pivot = 1, value
        elif (direction > 0 and value > pivot) or (direction < 0 and value < pivot):
            pivot = value
    return extrema >= p.osc_extrema


def _replan_allowed(state: ApfState, t_s: float, p: ApfParams) -> tuple[bool, bool]:
    """(allowed now, budget spent): one per ``replan_interval_s``, ``replan_per_minute`` in any 60 s, not
    counting the re-plans refunded since (``_refund``)."""
    recent = [t for t in state.replan_times if t_s - t < 60.0]
    if sum(t not in state.replan_refunded for t in recent) >= p.replan_per_minute:
        return False, True
    return (not recent or t_s - recent[-1] >= p.replan_interval_s), False


def _refund(state: ApfState, p: ApfParams) -> ApfState:
    """Take the re-plan that made the current path off the budget once that path has been followed for
    ``replan_refund_m``: it did its job. The budget is there against re-plans that change nothing (the vehicle
    stays where it is, or is sent back and forth), not against a run of useful ones among many slow movers, where
    a budget of the last minute, spent, left the vehicle without a re-plan when it was really stuck."""
    if p.replan_refund_m <= 0.0 or state.path_version == 0 or state.s_m < p.replan_refund_m:
        return state
    made = [t for t in state.replan_times if t <= state.path_since_s + 1e-9]
    if not made or made[-1] in state.replan_refunded:
        return state
    keep = tuple(t for t in state.replan_refunded if state.t_s - t < 60.0)
    return replace(state, replan_refunded=(*keep, made[-1]))


def _request(
    state: ApfState,
    world: ApfWorld,
    pos: Vec,
    vel: Vec,
    seen: _Seen,
    blocking: tuple[npt.NDArray[np.int64], Vec],
    reason: str,
    p: ApfParams,
) -> ReplanRequest:
    start = np.clip(pos + vel * p.replan_lead_s, world.lower_enu_m, world.upper_enu_m)
    spheres: list[Vec] = []
    speed = row_norms(seen.vel) if seen.vel.size else np.zeros(0)
    blocked_idx, blocked_at = blocking
    chosen = {int(i): blocked_at[k] for k, i in enumerate(blocked_idx)}
    near = row_norms(seen.pos - pos) < p.replan_near_m if seen.pos.size else np.zeros(0, dtype=bool)
    for j in np.nonzero(near & (speed < p.slow_mps))[0].tolist():
        chosen.setdefault(j, seen.pos[j])
    r_safe = world.vehicle.r_safe_m
    core: list[Vec] = []
    for i, centre in sorted(chosen.items()):
        radius = seen.radius[i] + min(speed[i] * p.replan_inflate_s, p.replan_inflate_cap_m) + seen.sigma[i]
        room = norm3(start - centre) - r_safe - 0.05
        spheres.append(np.array([*centre, max(min(radius, room), 0.05)]))
        core.append(np.array([*centre, max(min(seen.radius[i] + seen.sigma[i], room), 0.05)]))
    return ReplanRequest(
        start_enu_m=start,
        goal_enu_m=state.guide.goal_enu_m.copy(),
        spheres=np.array(spheres).reshape(-1, 4),
        reason=reason,
        core_spheres=np.array(core).reshape(-1, 4),
        resume_enu_m=_rest_of_path(state.guide, state.s_m),
        clearance_m=p.replan_clearance_m,
    )


def _rest_of_path(guide: Guide, s_m: float) -> Vec:
    """The guide from arc length ``s_m`` (its point there first) to the goal."""
    rest = guide.points_enu_m[guide.s_m > s_m + 1e-6]
    return np.vstack([guide.point_at(s_m), rest]) if len(rest) else np.zeros((0, 3))


# -- the step -----------------------------------------------------------------------------------------------------


WantFilter = Callable[[Vec, Vec, Vec, Tracks, float], Vec]


def step(
    state: ApfState,
    own: OwnState,
    tracks: Tracks,
    world: ApfWorld,
    params: ApfParams,
    t_s: float,
    want_filter: WantFilter | None = None,
) -> StepResult:
    """One control tick at time ``t_s`` (see the module docstring).

    ``want_filter(pos, vel, v_want, tracks, t_s) -> v_want`` may replace the field's wanted velocity before the
    shield and the limits (how a baseline such as ORCA is flown through the same machinery); it must be pure."""
    lim = _limits(world.vehicle, params)
    first = not math.isfinite(state.t_s)
    dt = min(max(t_s - state.t_s, 1e-3), 0.25) if not first else 0.05
    pos_m, vel_m = np.asarray(own.pos_enu_m, dtype=np.float64), np.asarray(own.vel_enu_mps, dtype=np.float64)
    age = t_s - own.t_s
    fresh = math.isfinite(age) and age <= params.stale_after_s and math.isfinite(float(pos_m.sum() + vel_m.sum()))
    if fresh:
        pos, vel = pos_m + vel_m * max(age, 0.0), vel_m
    else:
        pos, vel = state.p_ref + state.v_cmd * dt, state.v_cmd
    # the last command, unless the vehicle has not followed it: then what it really does (its course turns at the
    # yaw rate at any speed above a creep, so a command turned faster than that while nearly stopped is not flown;
    # shaping from it, and rolling it out in the shield, would assume a course change the vehicle never made)
    v_prev = state.v_cmd if not first and norm3(state.v_cmd - vel) <= params.follow_tol_mps else vel
    turns = _turns(state.turns, tracks, params) if params.turn_grow > 0.0 or params.hurry_frac > 0.0 else None
    st = replace(state, t_s=t_s, p_ref=pos, path_since_s=t_s if first else state.path_since_s, turns=turns)
    events: list[ApfEvent] = []
    if not fresh and st.mode not in (ApfMode.DONE,) and st.hold_reason != "own state stale":
        st = replace(_enter_hold(st, t_s, "own state stale"), hold_since_s=t_s)
        events.append(ApfEvent(t_s=t_s, kind="hold", detail="own state stale"))
    elif fresh and st.mode == ApfMode.HOLD and st.hold_reason == "own state stale":
        st = replace(st, mode=ApfMode.TRACK, hold_reason="", hold_pos=None, history=(), path_since_s=t_s)
    if st.mode == ApfMode.STUCK:
        st = replace(st, mode=ApfMode.REPLAN)
    if st.mode in (ApfMode.HOLD, ApfMode.REPLAN, ApfMode.DONE):
        request = None
        if st.mode == ApfMode.HOLD and st.hold_reason == "replan failed" and params.replan:
            allowed, _ = _replan_allowed(st, t_s, params)
            if allowed and t_s - (st.replan_times[-1] if st.replan_times else -math.inf) >= params.hold_retry_s:
                seen = _seen(tracks, t_s, params)
                request = _request(st, world, pos, np.zeros(3), seen, _no_blocking(), "retry", params)
                st = replace(st, replan_times=(*st.replan_times, t_s))
                events.append(ApfEvent(t_s=t_s, kind="replan_request", detail="retry"))
        command, st = _brake(st, world, pos, v_prev, dt, lim)
        events.extend(_mode_events(state, st, t_s))
        return StepResult(command=command, state=st, events=tuple(events), replan=request)
    return _fly(state, st, pos, vel, v_prev, tracks, world, params, lim, dt, events, want_filter)


def _turns(memory: TurnMemory | None, tracks: Tracks, p: ApfParams) -> TurnMemory:
    return update_turns(
        memory, tracks.ids, np.asarray(tracks.t_s, dtype=np.float64), np.asarray(tracks.vel_enu_mps),
        decay_s=p.turn_decay_s, initial_rad_s=math.radians(p.turn_rate_hi_dps),
    )  # fmt: skip


def _no_blocking() -> tuple[npt.NDArray[np.int64], Vec]:
    return np.zeros(0, dtype=np.int64), np.zeros((0, 3))


def _repulsion(pos: Vec, vel: Vec, seen: _Seen, vehicle: VehicleLimits, p: ApfParams) -> tuple[Vec, Vec]:
    clearance = seen.radius + vehicle.radius_m + p.dyn_margin_m + seen.sigma
    if p.repulsion == "velocity":
        return repulsion_velocity(pos, vel, seen.pos, seen.vel, clearance, p.eta_rep, p.d0_m, p.horizon_s)
    if p.repulsion == "position":
        return repulsion_position(pos, seen.pos, clearance, p.eta_rep, p.d0_m)
    return np.zeros(3), np.full(seen.pos.shape[0], math.inf)


def _shield_limits(world: ApfWorld, lim: _Limits, p: ApfParams) -> ShieldLimits:
    vehicle = world.vehicle
    return ShieldLimits(
        max_speed_mps=lim.max_speed_mps,
        max_accel_mps2=lim.accel_mps2,
        yaw_rate_rad_s=lim.yaw_rate_rad_s,
        pitch_slope=lim.slope,
        static_need_m=vehicle.r_safe_m - p.static_tolerance_m,
        fence_side_m=0.2,
        fence_top_m=min(vehicle.r_safe_m, 0.5) + 0.05,
        fence_floor_m=0.05,
        dt_s=p.shield_dt_s,
        hold_s=p.shield_hold_s,
        horizon_s=p.shield_horizon_s,
        lag_s=p.static_lag_s,
        grow_cap_s=p.reach_cap_s if p.turn_grow > 0.0 else math.inf,
        latest_violation=p.shield_latest,
    )


def _speed(st: ApfState, s_m: float, d_goal: float, vehicle: VehicleLimits, lim: _Limits, p: ApfParams) -> float:
    # the goal's own stop comes from the distance to it (a vehicle pushed off the path's end, where the guide's
    # schedule reaches 0, must still be able to fly back to the goal)
    v_ref = min(
        lim.cruise_mps,
        st.guide.speed_limit_mps(s_m, lim.brake_mps2, goal=False),
        math.sqrt(2.0 * lim.brake_mps2 * d_goal),
        p.goal_gain * d_goal,
    )
    floor = min(vehicle.min_speed_mps, lim.cruise_mps)
    if floor > 0.0 and d_goal > floor**2 / (2.0 * lim.brake_mps2) + p.goal_accept_m:
        v_ref = max(v_ref, floor)
    return v_ref


def _hurry(st: ApfState, pos: Vec, seen: _Seen, vehicle: VehicleLimits, lim: _Limits, p: ApfParams) -> _Limits:
    """The limits with the cruise speed raised to ``hurry_frac`` of the vehicle's max speed while a fast track seen
    turning is near (``planners.apf_reach``): among erratic movers every second is a chance for one to turn into the
    vehicle, and the ground hears of a turn only a report interval and the link's latency later; flying through
    faster leaves fewer such chances (the guide's corner speeds, the goal's braking and the shield still apply)."""
    hurry = min(p.hurry_frac * vehicle.max_speed_mps, lim.max_speed_mps)
    if hurry <= lim.cruise_mps or st.turns is None or not seen.vel.size:
        return lim
    near = (row_norms(seen.vel) >= p.hurry_track_mps) & (row_norms(seen.pos - pos) - seen.radius <= p.hurry_range_m)
    if not np.any(st.turns.rate_rad_s[near] > math.radians(p.turn_rate_lo_dps)):
        return lim
    return replace(lim, cruise_mps=hurry)


def _climbable(v: Vec, tangent: Vec, to_goal: Vec, slope: float) -> Vec:
    """``v`` (same speed) no steeper than the climb slope: a wanted velocity steeper than that (the carrot right
    below or above the vehicle) would be flattened to a hover by the limits, and the vehicle would stall there;
    instead it gains the horizontal speed it needs along the path's horizontal direction (else the goal's)."""
    vh = math.hypot(float(v[0]), float(v[1]))
    speed = norm3(v)
    if speed < 1e-6 or abs(float(v[2])) <= slope * vh + 1e-9:
        return v
    for ahead in (tangent, to_goal):
        h = math.hypot(float(ahead[0]), float(ahead[1]))
        if h > 1e-3:
            break
    else:
        return v
    ux, uy = float(ahead[0]) / h, float(ahead[1]) / h
    need = abs(float(v[2])) / slope
    # |vh + u x| = need, x >= 0: x = -(vh . u) + sqrt((vh . u)^2 - |vh|^2 + need^2)
    along = float(v[0]) * ux + float(v[1]) * uy
    x = -along + math.sqrt(max(along * along - vh * vh + need * need, 0.0))
    out = np.array([float(v[0]) + ux * x, float(v[1]) + uy * x, float(v[2])])
    return out * (speed / norm3(out))


def _fly(
    before: ApfState,
    st: ApfState,
    pos: Vec,
    vel: Vec,
    v_prev: Vec,
    tracks: Tracks,
    world: ApfWorld,
    p: ApfParams,
    lim: _Limits,
    dt: float,
    events: list[ApfEvent],
    want_filter: WantFilter | None = None,
) -> StepResult:
    """TRACK / AVOID: the field, the speed schedule, the shield, the limits, then the detectors."""
    t_s, guide, vehicle = st.t_s, st.guide, world.vehicle
    speed_now = norm3(vel)
    s_m, foot = guide.project(pos, st.s_m, 0.5, max(5.0, 3.0 * speed_now * dt + 2.0))
    goal = guide.goal_enu_m
    d_goal = norm3(goal - pos)
    if d_goal <= p.goal_accept_m and speed_now <= p.done_speed_mps:
        st = replace(st, mode=ApfMode.DONE, s_m=s_m, hold_pos=pos.copy())
        command, st = _brake(st, world, pos, v_prev, dt, lim)
        events += [
            ApfEvent(t_s=t_s, kind="done", detail=f"{d_goal:.2f} m from the goal"),
            *_mode_events(before, st, t_s),
        ]
        return StepResult(command=command, state=st, events=tuple(events))
    tangent = _unit(guide.point_at(s_m + p.tangent_m + p.tangent_time_s * speed_now) - foot)
    if norm3(tangent) < 0.5:
        tangent = guide.tangents[-1]
    carrot = foot + tangent * min(max(p.carrot_min_m, p.carrot_time_s * speed_now), guide.length_m - s_m)
    seen = _seen(tracks, t_s, p)
    rep, rho = _repulsion(pos, vel, seen, vehicle, p)
    fast = max(norm3(v_prev), lim.max_speed_mps)
    reach = fast * (p.shield_hold_s + fast / lim.accel_mps2 + p.shield_dt_s) + vehicle.r_safe_m + 0.5
    cache = st.near_cache
    if cache is None or norm3(pos - cache[0]) + reach > cache[1]:
        cache = (pos.copy(), reach + 2.0, *world.near(pos, reach + 2.0))
        st = replace(st, near_cache=cache)
    kinds, params = cache[2], cache[3]
    band = band_force(pos, foot, kinds, params, vehicle.r_safe_m, p.static_band_m, p.eta_static)
    raw = attraction(pos, goal, carrot, p.eta_goal, p.eta_path, p.d1_m) + rep + band
    w = 1.0 - math.exp(-dt / p.filter_tau_s)
    force = w * raw + (1.0 - w) * st.force
    hurried = _hurry(st, pos, seen, vehicle, lim, p)
    if hurried is not lim and p.hurry_static_m > 0.0 and kinds.size:
        clear_m = nearest_static(float(pos[0]), float(pos[1]), float(pos[2]), kinds, params)[0]
        hurried = hurried if clear_m >= vehicle.r_safe_m + p.hurry_static_m else lim
    v_ref = _speed(st, s_m, d_goal, vehicle, hurried, p)
    v_want = _climbable(_unit(force) * v_ref, tangent, goal - pos, lim.slope)
    if want_filter is not None:
        v_want = np.asarray(want_filter(pos, vel, v_want, tracks, t_s), dtype=np.float64)
    need = seen.radius + vehicle.radius_m + p.dyn_margin_m + seen.sigma
    grow = p.sigma_growth * row_norms(seen.vel) if seen.vel.size else np.zeros(0)
    if p.turn_grow > 0.0 and st.turns is not None and grow.size:
        grow = grow + reach_growth(
            row_norms(seen.vel), st.turns.rate_rad_s, p.turn_grow,
            math.radians(p.turn_rate_lo_dps), math.radians(p.turn_rate_hi_dps),
        )  # fmt: skip
    closing = (row_norms(seen.vel) + lim.max_speed_mps) * p.shield_horizon_s if seen.vel.size else grow
    near = row_norms(seen.pos - pos) - need - grow * p.shield_horizon_s < closing
    # Following the path with no track near: the path itself keeps r_safe (it was checked exactly), and a straight
    # roll-out of a vehicle on a bending path that hugs r_safe would "see" the obstacles it bends around.
    calm = st.mode == ApfMode.TRACK and not (rho.size and float(np.min(rho)) < p.d0_m)
    calm = calm and norm3(pos - foot) < p.calm_offset_m
    if calm and kinds.size:
        # within a stop of r_safe (a rounded corner, a drift off the path): the static rollouts decide again, early
        # enough that the vehicle can still brake (switched on only inside r_safe, a drift at 1 m/s towards a
        # solid went 9 cm deeper before the shield could stop it)
        speed = norm3(v_prev)
        stop_m = speed * speed / (2.0 * lim.accel_mps2) + speed * (p.shield_hold_s + p.shield_dt_s)
        near_m = nearest_static(float(pos[0]), float(pos[1]), float(pos[2]), kinds, params)[0]
        calm = near_m >= vehicle.r_safe_m + (stop_m if p.calm_brake else 0.0)
    choice = shield(
        pos, v_prev, v_want, seen.pos[near], seen.vel[near], need[near], grow[near], kinds, params,
        world.lower_enu_m, world.upper_enu_m, _shield_limits(world, lim, p),
        check_static=p.shield_static and not calm, check_dynamic=p.shield_dynamic, prefer_side=st.shield_side,
        previous=st.shield_velocity, path=_follow_path(guide, s_m, p) if p.shield_follow else None,
    )  # fmt: skip
    v_cmd = shape(
        choice.velocity_enu_mps, v_prev, lim.max_speed_mps, lim.accel_mps2 * dt, lim.yaw_rate_rad_s * dt, lim.slope
    )
    intervened = choice.index != 0
    threat = intervened or bool(rho.size and float(np.min(rho)) < p.d0_m)
    threat_until = t_s + p.threat_hold_s if threat else st.threat_until_s
    normal = np.array([-tangent[1], tangent[0], 0.0])
    lateral = float(np.dot(pos - foot, _unit(normal)))
    st = replace(
        st,
        s_m=s_m,
        force=force,
        threat_until_s=threat_until,
        mode=ApfMode.AVOID if t_s < threat_until else ApfMode.TRACK,
        shield_side=choice.side if intervened and choice.side != 0 else st.shield_side if threat else 0,
        shield_interventions=st.shield_interventions + int(intervened),
        shield_velocity=choice.velocity_enu_mps.copy() if intervened else None,
        history=_history(st, t_s, s_m, lateral, p),
    )
    if intervened and before.shield_interventions == st.shield_interventions - 1 and before.mode != ApfMode.AVOID:
        events.append(ApfEvent(t_s=t_s, kind="shield", detail=f"candidate {choice.index}"))
    command, st = _command(st, world, pos, v_cmd, 0.5 * dt)
    st, request = _detect(st, world, pos, vel, seen, d_goal, lim, p, events)
    events.extend(_mode_events(before, st, t_s))
    return StepResult(command=command, state=st, events=tuple(events), replan=request)


def _follow_path(guide: Guide, s_m: float, p: ApfParams) -> tuple[Vec, Vec, Vec, Vec]:
    """The guide and the carrot rule as ``planners.apf_follow`` takes them."""
    follow = np.array([s_m, p.carrot_min_m, p.carrot_time_s, p.tangent_m, p.tangent_time_s])
    return guide.points_enu_m, guide.tangents, guide.s_m, follow


def _detect(
    st: ApfState,
    world: ApfWorld,
    pos: Vec,
    vel: Vec,
    seen: _Seen,
    d_goal: float,
    lim: _Limits,
    p: ApfParams,
    events: list[ApfEvent],
) -> tuple[ApfState, ReplanRequest | None]:
    """Stuck, oscillation and blocked-ahead detectors, and the re-plan they ask for (rate-limited)."""
    if not p.replan:
        return st, None
    st = _refund(st, p)
    t_s = st.t_s
    settled = t_s - st.path_since_s >= p.stuck_window_s
    found: list[str] = []
    if settled and d_goal > 1.0 and _stuck(st.history, t_s, st.s_m, p):
        found.append("stuck")
    if settled and _oscillating(st.history, t_s, p):
        found.append("oscillation")
    blocking = _no_blocking()
    if t_s - st.blocked_checked_s >= p.blocked_period_s - 1e-9:
        st = replace(st, blocked_checked_s=t_s)
        need = seen.radius + world.vehicle.r_safe_m + seen.sigma
        ahead = max(p.blocked_ahead_m, p.blocked_ahead_s * lim.cruise_mps)
        horizon = ahead / lim.cruise_mps + p.blocked_window_s
        speed = row_norms(seen.vel)
        slow = speed < p.blocking_max_speed_mps  # fast tracks pass: the field handles them
        # ... except one that goes our way slower than we do: it stays on the path ahead (we would only follow it)
        tangent = _unit(st.guide.point_at(st.s_m + 1.0) - st.guide.point_at(st.s_m))
        along = seen.vel @ tangent if seen.vel.size else np.zeros(0)
        slow |= (along > p.overtake_cos * speed) & (along < p.overtake_frac * lim.cruise_mps)
        near = (row_norms(seen.pos - pos) - need - row_norms(seen.vel) * horizon < ahead + 1.0) & slow
        found_idx, at = blocking_tracks(
            st.guide, st.s_m, seen.pos[near], seen.vel[near], need[near], lim.cruise_mps, ahead, p.blocked_window_s
        )
        blocking = (np.nonzero(near)[0][found_idx], at)
    if blocking[0].size:
        found.append("blocked")
    if not found:
        return st, None
    allowed, spent = _replan_allowed(st, t_s, p)
    reason = "+".join(found)
    if not allowed or spent:
        return st, None  # rate-limited (or the budget of the last minute spent): the field keeps flying
    for kind in found:
        events.append(ApfEvent(t_s=t_s, kind=kind, detail=",".join(seen_ids(blocking[0], kind))))
    request = _request(st, world, pos, vel, seen, blocking, reason, p)
    events.append(ApfEvent(t_s=t_s, kind="replan_request", detail=reason))
    mode = ApfMode.REPLAN if found == ["blocked"] else ApfMode.STUCK
    return replace(st, mode=mode, replan_times=(*st.replan_times, t_s)), request


def seen_ids(indices: npt.NDArray[np.int64], kind: str) -> list[str]:
    return [str(int(i)) for i in indices] if kind == "blocked" else []
