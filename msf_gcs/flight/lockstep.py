"""The lockstep harness: the simulator's sans-I/O autopilot and the ground loop on one simulated clock, no sockets.

Every message still goes through a MAVLink 2 encoder and parser in each direction (headers, ids, float32 rounding
are real), with an optional seeded loss per direction. Per 100 Hz simulator step: the ground's messages reach the
autopilot, the autopilot steps, its replies and broadcasts reach the ground, and the ground ticks; the ground's
local clock is the simulation time. Deterministic (same inputs, same flight) and many times faster than real
time. Outcomes are judged from the **simulator's** log (its state records with true obstacle positions and its
events: collisions, geofence, limit clamps, failsafes), never from what the ground believed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from msf_gcs.flight.controller import FlightController, FlightOutcome
from sim import Autopilot, SimScenario
from vehicle_link.mavlink import dialect

__all__ = ["LockstepResult", "fly_lockstep"]


class _Pipe:
    """One direction: encode with the sender's ids, drop with probability ``loss``, parse at the receiver."""

    def __init__(self, system_id: int, component_id: int, loss: float, rng: np.random.Generator) -> None:
        self._encoder = dialect.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._decoder = dialect.MAVLink(None)
        self._loss = loss
        self._rng = rng
        self.sent = 0
        self.dropped = 0

    def carry(self, messages: list[Any]) -> list[Any]:
        out: list[Any] = []
        for msg in messages:
            self.sent += 1
            data = bytes(msg.pack(self._encoder))
            if self._loss > 0.0 and self._rng.random() < self._loss:
                self.dropped += 1
                continue
            out.extend(self._decoder.parse_buffer(data) or [])
        return out


@dataclass
class LockstepResult:
    outcome: FlightOutcome | None
    controller: FlightController
    records: list[dict[str, Any]] = field(default_factory=list)  # the simulator's state records (10 Hz)
    events: list[dict[str, Any]] = field(default_factory=list)  # the simulator's events
    sim_s: float = 0.0
    wall_s: float = 0.0
    dropped: tuple[int, int] = (0, 0)


def fly_lockstep(
    scenario: SimScenario,
    controller: FlightController,
    *,
    max_sim_s: float = 600.0,
    loss: float = 0.0,
    seed: int = 0,
    observe: Callable[[Autopilot], bool] | None = None,
    stop_on_collision: bool = False,
    tick_hz: float = 100.0,
    drop_down: Callable[[Any, float], bool] | None = None,
) -> LockstepResult:
    """Fly ``controller`` against a simulated vehicle of ``scenario`` until the flight ends or ``max_sim_s`` of
    simulation time has passed (one more second lets the log complete). ``observe(autopilot)`` runs after every
    simulator step and returns whether it saw a collision; with ``stop_on_collision`` the run ends there.
    ``drop_down(msg, t_s)`` may drop vehicle-to-ground messages (a frozen telemetry stream, for instance)."""
    started = time.perf_counter()
    autopilot = Autopilot(scenario, tick_hz=tick_hz)
    rng = np.random.default_rng(seed)
    up = _Pipe(controller.config.system_id, controller.config.component_id, loss, rng)
    down = _Pipe(1, 1, loss, rng)
    result = LockstepResult(outcome=None, controller=controller)
    to_vehicle = up.carry(controller.start(0.0))
    dt = autopilot.dt_s
    ended_at: float | None = None
    k = 0
    while True:
        t = (k + 1) * dt
        replies: list[Any] = []
        for msg in to_vehicle:
            replies += [o.msg for o in autopilot.on_message(msg, autopilot.t_s, 0)]
        replies += [o.msg for o in autopilot.on_tick(t)]
        collided = observe(autopilot) if observe is not None else False
        to_ground = down.carry(replies)
        outgoing: list[Any] = []
        for msg in to_ground:
            if drop_down is None or not drop_down(msg, t):
                outgoing += controller.on_message(msg, t)
        outgoing += controller.on_tick(t)
        to_vehicle = up.carry(outgoing)
        result.events += autopilot.events
        result.records += autopilot.records
        autopilot.events.clear()
        autopilot.records.clear()
        k += 1
        if ended_at is None and (controller.outcome is not None or (stop_on_collision and collided)):
            ended_at = t
        if (ended_at is not None and t - ended_at >= 1.0) or t >= max_sim_s:
            break
    result.outcome = controller.outcome
    result.sim_s = autopilot.t_s
    result.wall_s = time.perf_counter() - started
    result.dropped = (up.dropped, down.dropped)
    return result
