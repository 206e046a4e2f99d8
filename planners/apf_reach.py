"""Turn-aware reach of the tracks: how far a mover seen turning may stray from its constant-velocity prediction.

A track is predicted at constant velocity (``planners.apf``), but an erratic mover turns its course in jumps at
random times, and the ground learns of a turn only with the next report that describes it (the report interval
plus the link's latency later, a dropout adds another interval). Over that information delay the mover may be
anywhere its course could have turned to: a mover of speed ``s`` that turns by ``theta`` is ``2 s t sin(theta /
2)`` from its prediction after ``t``. So the safety shield's tube of a track that has been **seen turning** grows
faster, by ``turn_grow`` times its speed per second, up to ``reach_cap_s`` of prediction (beyond it the vehicle
will have heard of the turn and the next ticks react); a track seen flying straight keeps the plain tube.

The turn rate of each track is estimated from its own reports only (ADS-B: course and speed): between two
reports the course change over the time between them, kept as a peak that decays with ``turn_decay_s`` (a turn
is remembered for a few seconds; a mover that stops turning is trusted again). A track never seen before counts
as turning at ``turn_rate_hi_dps`` (unknown: the conservative reading). Pure functions of arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["TurnMemory", "reach_growth", "update_turns"]

Vec = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class TurnMemory:
    """Per track (by id): the time its last report describes, that report's course (rad, ENU, ``nan`` when too
    slow to have one) and the estimated turn rate (rad/s)."""

    ids: tuple[str, ...] = ()
    t_s: Vec = field(default_factory=lambda: np.zeros(0))
    course_rad: Vec = field(default_factory=lambda: np.zeros(0))
    rate_rad_s: Vec = field(default_factory=lambda: np.zeros(0))


def _courses(vel: Vec, min_speed_mps: float) -> Vec:
    speed = np.hypot(vel[:, 0], vel[:, 1])
    return np.where(speed >= min_speed_mps, np.arctan2(vel[:, 1], vel[:, 0]), np.nan)


def update_turns(
    memory: TurnMemory | None,
    ids: tuple[str, ...],
    t_s: Vec,
    vel_enu_mps: Vec,
    *,
    decay_s: float,
    initial_rad_s: float,
    min_speed_mps: float = 0.3,
    max_gap_s: float = 3.0,
) -> TurnMemory:
    """The memory after seeing the tracks ``ids`` (reports describing ``t_s``, velocities ``vel_enu_mps``).

    A track whose report is newer than the remembered one updates its rate to ``max(|course change| / dt,
    rate * exp(-dt / decay_s))``; a course change is counted only when both reports have a course and are at most
    ``max_gap_s`` apart (else the rate only decays). A new track starts at ``initial_rad_s``. Tracks no longer
    seen are forgotten."""
    t_new = np.asarray(t_s, dtype=np.float64)
    if memory is not None and memory.ids == ids and np.array_equal(memory.t_s, t_new):
        return memory  # no new report (most control ticks: reports come at a few Hz)
    vel = np.asarray(vel_enu_mps, dtype=np.float64).reshape(-1, 3)
    course = _courses(vel, min_speed_mps)
    n = len(ids)
    rate = np.full(n, float(initial_rad_s))
    t_old = np.full(n, np.nan)
    c_old = np.full(n, np.nan)
    r_old = np.full(n, np.nan)
    if memory is not None and memory.ids:
        if memory.ids == ids:
            t_old, c_old, r_old = memory.t_s, memory.course_rad, memory.rate_rad_s
        else:
            where = {name: k for k, name in enumerate(memory.ids)}
            idx = np.array([where.get(name, -1) for name in ids], dtype=np.int64)
            known = idx >= 0
            t_old[known] = memory.t_s[idx[known]]
            c_old[known] = memory.course_rad[idx[known]]
            r_old[known] = memory.rate_rad_s[idx[known]]
    known = ~np.isnan(t_old)
    dt = t_new - np.where(known, t_old, t_new)
    newer = known & (dt > 1e-6)
    same = known & ~newer
    rate[same] = r_old[same]
    if np.any(newer):
        decayed = r_old[newer] * np.exp(-dt[newer] / decay_s)
        turn = np.abs((course[newer] - c_old[newer] + math.pi) % (2.0 * math.pi) - math.pi)
        valid = ~np.isnan(turn) & (dt[newer] <= max_gap_s)
        sample = np.where(valid, np.nan_to_num(turn) / np.maximum(dt[newer], 1e-6), 0.0)
        rate[newer] = np.maximum(decayed, sample)
    # a report at the same time (no new one) keeps the remembered course; a newer one replaces it
    kept_t = np.where(same, t_old, t_new)
    kept_c = np.where(same, c_old, course)
    return TurnMemory(ids=tuple(ids), t_s=kept_t, course_rad=kept_c, rate_rad_s=rate)


def reach_growth(speed_mps: Vec, rate_rad_s: Vec, turn_grow: float, rate_lo_rad_s: float, rate_hi_rad_s: float) -> Vec:
    """The extra growth rate (m/s) of each track's tube: ``turn_grow`` times its speed, scaled by how much it has
    been seen turning (0 at or below ``rate_lo``, 1 at or above ``rate_hi``, linear between)."""
    span = max(rate_hi_rad_s - rate_lo_rad_s, 1e-9)
    share = np.clip((np.asarray(rate_rad_s) - rate_lo_rad_s) / span, 0.0, 1.0)
    return np.asarray(turn_grow * np.asarray(speed_mps) * share, dtype=np.float64)
