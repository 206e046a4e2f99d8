"""The avoiders a flight can use: one interface over the APF variants (and ORCA-3D in the ``bench`` extra).

An avoider turns the own state and the ADS-B tracks into one setpoint per control tick (ENU, see
``planners.apf``) and runs its own re-plans. Registered names: ``apf`` (ours: velocity-aware repulsion, safety
shield, re-planning), ``position`` (the paper's APF, corrected per NOTES, with position-only repulsion and no
shield against movers or re-planning), ``none`` (pure pursuit of the global path: no avoidance at all), and
``orca`` (RVO2-3D, only when ``jt-pyrvo23d`` is installed; ``msf_gcs.flight.orca``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from msf_gcs.flight.plan import FlightPlan
from planners import ApfCommand, ApfEvent, ApfMode, ApfParams, ApfWorld, OwnState, Tracks, replan
from planners.apf import initial_state, replanned, step
from planners.apf_kernels import warm_up

__all__ = [
    "AVOIDERS",
    "ApfAvoider",
    "Avoider",
    "AvoiderStats",
    "AvoiderStep",
    "available_avoiders",
    "count_events",
    "make_avoider",
]


@dataclass(frozen=True, kw_only=True, eq=False)
class AvoiderStep:
    command: ApfCommand
    mode: ApfMode
    events: tuple[ApfEvent, ...]


@dataclass
class AvoiderStats:
    replans: int = 0
    replans_failed: int = 0
    replan_ms: list[float] = field(default_factory=list)
    stuck: int = 0
    oscillations: int = 0
    blocked: int = 0
    holds: int = 0
    shield: int = 0
    first_detection_s: float | None = None


class Avoider(Protocol):
    name: str
    stats: AvoiderStats

    def step(self, own: OwnState, tracks: Tracks, t_s: float) -> AvoiderStep: ...


class ApfAvoider:
    """``planners.apf`` with its re-plans run at once (synchronously: deterministic in the lockstep harness; a
    re-plan takes milliseconds, within one control period)."""

    def __init__(self, plan: FlightPlan, params: ApfParams, name: str = "apf") -> None:
        self.name = name
        self.plan = plan
        self.params = params
        self.world = ApfWorld.from_scenario(plan.scenario)
        self.state = initial_state(plan.path_enu_m, plan.scenario.vehicle, params)
        self.stats = AvoiderStats()
        warm_up()  # numba kernels loaded now, not in the first control tick

    @property
    def path_enu_m(self) -> npt.NDArray[np.float64]:
        """The path being followed (the plan's, or the last re-plan's)."""
        return np.asarray(self.state.guide.points_enu_m)

    def step(self, own: OwnState, tracks: Tracks, t_s: float) -> AvoiderStep:
        result = step(self.state, own, tracks, self.world, self.params, t_s)
        self.state = result.state
        events = list(result.events)
        if result.replan is not None:
            started = time.perf_counter()
            path = replan(self.plan.scenario, result.replan)
            self.stats.replan_ms.append((time.perf_counter() - started) * 1e3)
            self.state, more = replanned(self.state, path, t_s, self.params)
            events.extend(more)
        self._count(events, t_s)
        return AvoiderStep(command=result.command, mode=self.state.mode, events=tuple(events))

    def _count(self, events: list[ApfEvent], t_s: float) -> None:
        count_events(self.stats, events, t_s)


_COUNTED = {
    "replan_request": "replans",
    "replan_failed": "replans_failed",
    "stuck": "stuck",
    "oscillation": "oscillations",
    "blocked": "blocked",
    "hold": "holds",
    "shield": "shield",
}


def count_events(stats: AvoiderStats, events: list[ApfEvent], t_s: float) -> None:
    """Add the avoider's events to its counters (and note the first stuck/oscillation/blocked detection)."""
    for event in events:
        name = _COUNTED.get(event.kind)
        if name is not None:
            setattr(stats, name, getattr(stats, name) + 1)
        if event.kind in ("stuck", "oscillation", "blocked") and stats.first_detection_s is None:
            stats.first_detection_s = t_s


AVOIDERS: dict[str, ApfParams] = {
    "apf": ApfParams(),
    "position": ApfParams(repulsion="position", shield_dynamic=False, replan=False),
    "none": ApfParams(repulsion="none", shield_dynamic=False, replan=False),
}


def _orca_factory() -> Callable[[FlightPlan], Avoider] | None:
    try:
        from msf_gcs.flight.orca import OrcaAvoider, orca_available
    except ImportError:
        return None
    return OrcaAvoider if orca_available() else None


def available_avoiders() -> list[str]:
    """The avoider names usable here (``orca`` only with ``jt-pyrvo23d`` installed)."""
    return [*AVOIDERS, *(["orca"] if _orca_factory() is not None else [])]


def make_avoider(name: str, plan: FlightPlan, params: ApfParams | None = None) -> Avoider:
    """An avoider by name; ``params`` overrides the APF variants' parameters. Raises ``ValueError`` naming it."""
    if name in AVOIDERS:
        return ApfAvoider(plan, params or AVOIDERS[name], name)
    if name == "orca":
        factory = _orca_factory()
        if factory is None:
            raise ValueError("--avoider orca: needs the 'bench' extra (jt-pyrvo23d), which is not installed")
        return factory(plan)
    raise ValueError(f"--avoider: unknown avoider {name!r} (known: {', '.join(sorted([*AVOIDERS, 'orca']))})")
