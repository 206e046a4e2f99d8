"""One benchmark run: one episode of a suite flown by one avoider in the lockstep harness, judged from the truth.

The ground loop plans the episode's scenario (the same deterministic plan the generator made), takes off, holds
at the start until the suite's departure time, flies with the avoider (tracks from ADS-B only; radii from the
suite's traffic registry) and ends hovering at the goal. Every 100 Hz simulator step the **truth** is measured
here, with code of its own: the movers' true centres from ``planners.dynamic`` (an implementation independent of
the simulator's ``sim.motion``), exact static distances from ``planners.apf_kernels.nearest_static``, the bounds;
plus the simulator's own events (collisions, geofence, limit clamps, failsafes) as a cross-check.

Outcome: ``collision`` (the vehicle's centre came closer than ``vehicle.radius_m`` to a mover's surface or a
static surface at any step after take-off), else ``success`` (at the goal within the time limit), ``hold`` (the
avoider held and did not recover), ``timeout`` (not at the goal within the time limit) or ``failed``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from msf_gcs.flight import FlightConfig, FlightController, FlightPlan, fly_lockstep, make_avoider
from msf_gcs.flight.summary import setpoint_stats
from msf_gcs.plan_file import plan_to_dict
from planners import ApfParams, Scenario, load_scenario, plan
from planners.apf_kernels import nearest_static
from planners.dynamic import motion_states
from planners.geometry import pack_obstacles
from sim import Autopilot, read_scenario
from vehicle_link import RadiusRegistry

__all__ = ["EpisodeRun", "Truth", "run_episode", "total_steering_deg"]

Vec = npt.NDArray[np.float64]
_TICK_HZ = 100.0


class Truth:
    """Per-step truth of a flight (see the module docstring), recorded for the whole flight."""

    def __init__(self, scenario: Scenario, horizon_s: float) -> None:
        self.vehicle = scenario.vehicle
        times = np.arange(0.0, horizon_s + 1.0, 1.0 / _TICK_HZ)
        movers = scenario.dynamic_obstacles
        self.ids = tuple(m.id for m in movers)
        self.radii = np.array([m.radius_m for m in movers], dtype=np.float64)
        self.centres = (
            np.stack([motion_states(m.motion, times)[0] for m in movers], axis=1)
            if movers
            else np.zeros((len(times), 0, 3))
        )
        self.kinds, self.params, _ = pack_obstacles(scenario.obstacles)
        self.lower = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
        self.upper = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64)
        self.t: list[float] = []
        self.pos: list[Vec] = []
        self.vel: list[Vec] = []
        self.dyn: list[float] = []
        self.static: list[float] = []
        self.collided_at: float | None = None

    def __call__(self, ap: Autopilot) -> bool:
        """Record the step; returns True once a collision is seen (the run may stop there)."""
        k = round(ap.t_s * _TICK_HZ)
        p = np.asarray(ap.pos_enu(), dtype=np.float64)
        n, e, d = ap.state.vel_ned_mps
        self.t.append(ap.t_s)
        self.pos.append(p)
        self.vel.append(np.array([e, n, -d]))
        if self.radii.size and k < len(self.centres):
            gap = float(np.min(np.linalg.norm(self.centres[k] - p, axis=1) - self.radii))
        else:
            gap = math.inf
        static, _, _, _ = nearest_static(float(p[0]), float(p[1]), float(p[2]), self.kinds, self.params)
        self.dyn.append(gap)
        self.static.append(static)
        if not ap.state.landed and min(gap, static) < self.vehicle.radius_m and self.collided_at is None:
            self.collided_at = ap.t_s
        return self.collided_at is not None

    def window(self, start_s: float, end_s: float) -> npt.NDArray[np.bool_]:
        t = np.asarray(self.t)
        return (t >= start_s) & (t <= end_s)

    def blocking_onset_s(self, path_enu_m: Vec, start_s: float, end_s: float) -> float | None:
        """The first time in ``[start_s, end_s]`` at which a mover stands on the global path ahead of the vehicle:
        its centre within radius + vehicle radius of the polyline, slower than 0.5 m/s, projecting further along
        the path than the vehicle (a hovering or crawling blocker; a mover passing through the path does not
        block it)."""
        if not self.radii.size or len(path_enu_m) < 2 or not self.t or end_s < start_s:
            return None
        t = np.asarray(self.t)
        steps = np.flatnonzero((t >= start_s) & (t <= end_s))
        steps = steps[np.rint(t[steps] * _TICK_HZ).astype(np.int64) < len(self.centres)]
        if not steps.size:
            return None
        k = np.rint(t[steps] * _TICK_HZ).astype(np.int64)
        centres = self.centres[k]  # (T, M, 3)
        speed = np.linalg.norm(self.centres[np.minimum(k + 1, len(self.centres) - 1)] - centres, axis=2) * _TICK_HZ
        gap, along = _to_path(centres, path_enu_m)  # (T, M)
        _, own = _to_path(np.asarray(self.pos)[steps][:, None, :], path_enu_m)  # (T, 1)
        blocking = (gap <= self.radii[None, :] + self.vehicle.radius_m) & (speed < 0.5) & (along >= own)
        hit = np.flatnonzero(blocking.any(axis=1))
        return float(t[steps[hit[0]]]) if hit.size else None


def _to_path(points: Vec, path: Vec) -> tuple[Vec, Vec]:
    """Distance of each point of ``points`` (..., 3) to the polyline ``path`` and the arc length of its nearest
    point."""
    a, ab = path[:-1], np.diff(path, axis=0)
    length = np.linalg.norm(ab, axis=1)
    s0 = np.concatenate(([0.0], np.cumsum(length)[:-1]))
    rel = points[..., None, :] - a  # (..., S, 3)
    u = np.clip(np.einsum("...sj,sj->...s", rel, ab) / np.maximum(length**2, 1e-12), 0.0, 1.0)
    gap = np.linalg.norm(rel - u[..., None] * ab, axis=-1)
    best = np.argmin(gap, axis=-1)
    along = s0[best] + np.take_along_axis(u, best[..., None], axis=-1)[..., 0] * length[best]
    return np.take_along_axis(gap, best[..., None], axis=-1)[..., 0], along


def total_steering_deg(track: Vec, step_m: float = 0.1) -> float:
    """Total turning of a flown track resampled every ``step_m`` of arc length (NOTES: J3 on the flown track)."""
    if len(track) < 3:
        return 0.0
    seg = np.linalg.norm(np.diff(track, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    if s[-1] < 3 * step_m:
        return 0.0
    grid = np.arange(0.0, s[-1], step_m)
    points = np.stack([np.interp(grid, s, track[:, i]) for i in range(3)], axis=1)
    d = np.diff(points, axis=0)
    d = d[np.linalg.norm(d, axis=1) > 1e-9]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    return float(np.degrees(np.sum(np.arccos(np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)))))


@dataclass
class EpisodeRun:
    row: dict[str, Any]
    truth: Truth | None = None
    controller: FlightController | None = None
    path_enu_m: Vec = field(default_factory=lambda: np.zeros((0, 3)))


def _r(value: float | None, digits: int = 3) -> float | None:
    return None if value is None or not math.isfinite(value) else round(float(value), digits)


def run_episode(
    suite_dir: Path,
    entry: dict[str, Any],
    manifest: dict[str, Any],
    avoider_name: str,
    *,
    loss: float = 0.0,
    registry: bool = True,
    stop_on_collision: bool = True,
    keep: bool = False,
    params: ApfParams | None = None,
    replan_latency_s: float = 0.0,
    adsb_latency_s: float | None = None,
) -> EpisodeRun:
    """Fly one episode with one avoider; ``keep`` returns the truth and controller too (for pictures).

    ``replan_latency_s``: a re-plan's result is applied this much simulated time after the request (computed at
    once: deterministic; 0, the default, applies it in the same tick). ``adsb_latency_s``: the simulator's ADS-B
    reports describe the movers this long ago (the scenario's ``traffic.latency_s`` replaced)."""
    started = time.perf_counter()
    path = suite_dir / entry["file"]
    scenario = load_scenario(path)
    result = plan(scenario)
    document = plan_to_dict(result, scenario, {})
    default_radius = float(manifest.get("default_radius_m", 1.0))
    flight_plan = FlightPlan.from_document(document, default_radius_m=default_radius)
    if not registry:  # every track gets the conservative default radius
        flight_plan = replace(flight_plan, registry=RadiusRegistry({}, default_radius))
    depart = float(entry.get("depart_s", manifest.get("depart_s", 8.0)))
    certificate = entry.get("certificate") or {}
    limit = float(certificate.get("time_limit_s") or 3.0 * entry["nominal_time_s"])
    config = FlightConfig(
        depart_s=depart, land=False, flight_timeout_s=limit, hold_timeout_s=min(30.0, limit), quiet_streams=True
    )
    avoider = make_avoider(avoider_name, flight_plan, params, replan_latency_s=replan_latency_s)
    controller = FlightController(flight_plan, avoider, config)
    truth = Truth(scenario, depart + limit + 15.0)
    sim_scenario = read_scenario(path)
    if adsb_latency_s is not None:
        sim_scenario = replace(sim_scenario, traffic=replace(sim_scenario.traffic, latency_s=adsb_latency_s))
    run = fly_lockstep(
        sim_scenario,
        controller,
        max_sim_s=depart + limit + 10.0,
        loss=loss,
        seed=int(entry["index"]),
        observe=truth,
        stop_on_collision=stop_on_collision,
    )
    row = _row(
        entry,
        avoider_name,
        controller,
        truth,
        run.events,
        flight_plan,
        result.metrics.length_m if result.metrics else math.nan,
    )
    row["loss"] = loss
    row["registry"] = registry
    if replan_latency_s:
        row["replan_latency_s"] = replan_latency_s
    if adsb_latency_s is not None:
        row["adsb_latency_s"] = adsb_latency_s
    row["sim_s"] = _r(run.sim_s, 2)
    row["wall_s"] = _r(time.perf_counter() - started, 2)
    kept = EpisodeRun(row=row, path_enu_m=flight_plan.path_enu_m)
    if keep:
        kept.truth, kept.controller = truth, controller
    return kept


def _row(
    entry: dict[str, Any],
    avoider: str,
    c: FlightController,
    truth: Truth,
    events: list[dict[str, Any]],
    flight_plan: FlightPlan,
    plan_length_m: float,
) -> dict[str, Any]:
    outcome = c.outcome
    start = c.follow_start_s if math.isfinite(c.follow_start_s) else math.inf
    end = c.follow_end_s if math.isfinite(c.follow_end_s) else (truth.t[-1] if truth.t else start)
    inside = truth.window(start, end)
    track = np.asarray(truth.pos)[inside] if truth.pos and inside.any() else np.zeros((0, 3))
    airborne = truth.window(c.takeoff_s if math.isfinite(c.takeoff_s) else 0.0, math.inf)
    dyn = np.asarray(truth.dyn)
    static = np.asarray(truth.static)
    vel = np.asarray(truth.vel)[inside] if inside.any() else np.zeros((0, 3))
    collided = truth.collided_at is not None
    if collided:
        kind = "collision"
    elif outcome is not None and outcome.code == 0:
        kind = "success"
    elif outcome is not None and outcome.code == 7:
        kind = "hold"
    elif outcome is None or "time out" in outcome.reason:
        kind = "timeout"
    else:
        kind = "failed"
    flown = float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1))) if len(track) > 1 else 0.0
    horizontal = np.hypot(vel[:, 0], vel[:, 1]) if len(vel) else np.zeros(0)
    moving = horizontal > 0.3
    pitch = np.degrees(np.arctan2(np.abs(vel[moving, 2]), horizontal[moving])) if moving.any() else np.zeros(0)
    course = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0])) if len(vel) > 1 else np.zeros(0)
    rate = np.abs(np.diff(course)) * _TICK_HZ if len(course) > 1 else np.zeros(0)
    rate = rate[moving[1:]] if len(rate) else rate
    stats = c.avoider.stats
    sim_events = [e["event"] for e in events]
    nominal_t = float(entry["nominal_time_s"])
    follow_s = end - start if math.isfinite(c.follow_end_s) else math.nan
    onset = truth.blocking_onset_s(np.asarray(flight_plan.path_enu_m, dtype=np.float64), start, end)
    return {
        "index": entry["index"],
        "tier": entry["tier"],
        "file": entry["file"],
        "avoider": avoider,
        "certified": bool(entry.get("certified")),
        "outcome": kind,
        "code": outcome.code if outcome else None,
        "reason": outcome.reason if outcome else "no outcome",
        "collided_at_s": _r(truth.collided_at, 2),
        # a contact before departure (take-off, the hover at the start) is the episode's, not the avoider's
        "collided_before_departure": collided and truth.collided_at is not None and truth.collided_at < start,
        "min_clearance_dyn_m": _r(
            float(dyn[airborne].min()) - c.plan.scenario.vehicle.radius_m if airborne.any() and dyn.size else None
        ),
        "min_static_m": _r(float(static[inside].min()) if inside.any() else None),
        "sim_collisions": sim_events.count("collision"),
        "geofence_breaches": sim_events.count("geofence_breach"),
        "limit_clamps": sim_events.count("limit_clamp"),
        "failsafes": sim_events.count("failsafe"),
        "time_s": _r(follow_s, 2),
        "nominal_time_s": nominal_t,
        "time_ratio": _r(follow_s / nominal_t if nominal_t > 0 else math.nan),
        "flown_length_m": _r(flown, 2),
        "nominal_length_m": _r(plan_length_m, 2),
        "length_ratio": _r(flown / plan_length_m if kind == "success" and plan_length_m > 0 else math.nan),
        "total_steering_deg": _r(total_steering_deg(track), 1),
        "max_speed_mps": _r(float(np.linalg.norm(vel, axis=1).max()) if len(vel) else None),
        "max_pitch_deg": _r(float(pitch.max()) if pitch.size else 0.0, 2),
        "max_course_rate_dps": _r(float(np.degrees(rate.max())) if rate.size else 0.0, 1),
        "replans": stats.replans,
        "replans_failed": stats.replans_failed,
        "stuck": stats.stuck,
        "oscillations": stats.oscillations,
        "blocked": stats.blocked,
        "holds": stats.holds,
        "shield": stats.shield,
        "first_detection_s": _r(stats.first_detection_s - start if stats.first_detection_s is not None else None, 2),
        "blocking_onset_s": _r(onset - start if onset is not None else None, 2),
        "detection_latency_s": _r(
            max(0.0, stats.first_detection_s - onset)
            if onset is not None and stats.first_detection_s is not None
            else None,
            2,
        ),
        "replan_ms_max": _r(max(stats.replan_ms) if stats.replan_ms else None, 2),
        "setpoints": setpoint_stats([t for t in c.setpoint_times if start <= t <= end], 1.0 / c.config.rate_hz),
    }
