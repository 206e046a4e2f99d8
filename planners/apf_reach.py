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
from numba import njit

__all__ = ["TurnMemory", "reach_growth", "turn_kernel", "update_turns"]

Vec = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class TurnMemory:
    """Per track (by id): the time its last report describes, that report's course (rad, ENU, ``nan`` when too
    slow to have one) and the estimated turn rate (rad/s)."""

    ids: tuple[str, ...] = ()
    t_s: Vec = field(default_factory=lambda: np.zeros(0))
    course_rad: Vec = field(default_factory=lambda: np.zeros(0))
    rate_rad_s: Vec = field(default_factory=lambda: np.zeros(0))


@njit(cache=True, nogil=True)
def turn_kernel(
    t_old: Vec,
    c_old: Vec,
    r_old: Vec,
    t_new: Vec,
    vel: Vec,
    decay_s: float,
    initial_rad_s: float,
    min_speed_mps: float,
    max_gap_s: float,
) -> tuple[Vec, Vec, Vec]:
    """The update of ``update_turns`` on aligned arrays (``t_old`` NaN: a track not seen before)."""
    n = t_new.shape[0]
    t_out, c_out, r_out = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        course = math.atan2(vel[i, 1], vel[i, 0]) if math.hypot(vel[i, 0], vel[i, 1]) >= min_speed_mps else math.nan
        if math.isnan(t_old[i]):
            t_out[i], c_out[i], r_out[i] = t_new[i], course, initial_rad_s
            continue
        dt = t_new[i] - t_old[i]
        if dt <= 1e-6:  # no newer report: the remembered one stands
            t_out[i], c_out[i], r_out[i] = t_old[i], c_old[i], r_old[i]
            continue
        rate = r_old[i] * math.exp(-dt / decay_s)
        if dt <= max_gap_s and not (math.isnan(course) or math.isnan(c_old[i])):
            turn = abs((course - c_old[i] + math.pi) % (2.0 * math.pi) - math.pi)
            rate = max(rate, turn / dt)
        t_out[i], c_out[i], r_out[i] = t_new[i], course, rate
    return t_out, c_out, r_out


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
    rate * exp(-dt / decay_s))``; a course change is counted only when both reports have a course (a horizontal
    speed of at least ``min_speed_mps``) and are at most ``max_gap_s`` apart (else the rate only decays). A new
    track starts at ``initial_rad_s``. Tracks no longer seen are forgotten."""
    t_new = np.ascontiguousarray(t_s, dtype=np.float64)
    if memory is not None and memory.ids == ids and np.array_equal(memory.t_s, t_new):
        return memory  # no new report (most control ticks: reports come at a few Hz)
    vel = np.ascontiguousarray(vel_enu_mps, dtype=np.float64).reshape(-1, 3)
    n = len(ids)
    if memory is not None and memory.ids == ids:
        t_old, c_old, r_old = memory.t_s, memory.course_rad, memory.rate_rad_s
    else:
        t_old, c_old, r_old = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        if memory is not None and memory.ids:
            where = {name: k for k, name in enumerate(memory.ids)}
            for k, name in enumerate(ids):
                j = where.get(name, -1)
                if j >= 0:
                    t_old[k], c_old[k], r_old[k] = memory.t_s[j], memory.course_rad[j], memory.rate_rad_s[j]
    t_out, c_out, r_out = turn_kernel(
        t_old, c_old, r_old, t_new, vel, float(decay_s), float(initial_rad_s), float(min_speed_mps), float(max_gap_s)
    )
    return TurnMemory(ids=tuple(ids), t_s=t_out, course_rad=c_out, rate_rad_s=r_out)


def reach_growth(speed_mps: Vec, rate_rad_s: Vec, turn_grow: float, rate_lo_rad_s: float, rate_hi_rad_s: float) -> Vec:
    """The extra growth rate (m/s) of each track's tube: ``turn_grow`` times its speed, scaled by how much it has
    been seen turning (0 at or below ``rate_lo``, 1 at or above ``rate_hi``, linear between)."""
    span = max(rate_hi_rad_s - rate_lo_rad_s, 1e-9)
    share = np.clip((np.asarray(rate_rad_s) - rate_lo_rad_s) / span, 0.0, 1.0)
    return np.asarray(turn_grow * np.asarray(speed_mps) * share, dtype=np.float64)
