"""A virtual lossy network in virtual time: a ground state machine and a :class:`VehicleModel`, no sockets.

Every datagram goes through the MAVLink 2 codec; each way it is dropped with ``loss``, duplicated with
``duplicate`` and delayed (so overtaken) with ``reorder``, from a seeded generator. The clock is virtual, so
production timings (seconds of re-request intervals) run in milliseconds.
"""

from __future__ import annotations

import heapq
import itertools
import random
from dataclasses import dataclass, field
from typing import Any

from tests.vehicle_link.scripted import wire
from tests.vehicle_link.vehicle_model import VehicleModel

GROUND_IDS = (245, 190)
VEHICLE_IDS = (1, 1)


@dataclass
class VirtualNet:
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_s: float = 0.005
    max_delay_s: float = 0.05
    tick_s: float = 0.01
    seed: int = 0
    dropped: int = 0
    delivered: int = 0
    now_s: float = 0.0
    _rng: random.Random = field(init=False)
    _queue: list[tuple[float, int, str, Any]] = field(default_factory=list)
    _counter: itertools.count[int] = field(default_factory=itertools.count)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    def _transmit(self, messages: list[Any], to: str) -> None:
        ids = GROUND_IDS if to == "vehicle" else VEHICLE_IDS
        for msg in messages:
            if self._rng.random() < self.loss:
                self.dropped += 1
                continue
            copies = 2 if self._rng.random() < self.duplicate else 1
            for _ in range(copies):
                delay = self.latency_s
                if self._rng.random() < self.reorder:
                    delay += self._rng.uniform(0.0, self.max_delay_s)
                heapq.heappush(self._queue, (self.now_s + delay, next(self._counter), to, wire(msg, *ids)))

    def run(self, ground: Any, vehicle: VehicleModel, *, max_time_s: float = 3600.0) -> float:
        """Start ``ground``, run until its ``outcome`` is set (or ``max_time_s``); returns the virtual end time."""
        self._transmit(ground.start(self.now_s), "vehicle")
        while ground.outcome is None and self.now_s < max_time_s:
            next_tick = self.now_s + self.tick_s
            while self._queue and self._queue[0][0] <= next_tick:
                self.now_s, _, to, msg = heapq.heappop(self._queue)
                self.delivered += 1
                if to == "vehicle":
                    self._transmit(vehicle.on_message(msg, self.now_s), "ground")
                else:
                    self._transmit(ground.on_message(msg, self.now_s), "vehicle")
            self.now_s = next_tick
            self._transmit(vehicle.on_tick(self.now_s), "ground")
            self._transmit(ground.on_tick(self.now_s), "vehicle")
        return self.now_s
