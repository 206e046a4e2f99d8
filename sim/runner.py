"""The I/O loop: owns the clock and the sockets, feeds the autopilot, writes the flight log.

Simulation time advances in fixed ticks (``tick_hz``, default 100 Hz); the wall clock is only used to pace them:
tick ``k`` is due at ``start + k * dt / speedup``. If the machine falls behind, the loop runs ticks back to back
to catch up, but never more than ``MAX_CATCH_UP_S`` of simulation time: beyond that the schedule slips and
simulation time stretches (as Gazebo's real-time factor drops under load). A burst of simulated seconds would
be a span in which no client can answer (at ``--speedup 10``, 0.1 s of wall time is a second of flight: an
offboard-loss failsafe the ground could not prevent). Every vehicle timer and every ``time_boot_ms`` is in
simulation time.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from sim.autopilot import Autopilot
from sim.messages import Outgoing
from sim.scenario import SimScenario
from sim.transport import Endpoint, LinkSpec, Listener, open_link

__all__ = ["DEFAULT_LINKS", "MAX_CATCH_UP_S", "Simulator", "json_line", "pace"]

log = logging.getLogger(__name__)

DEFAULT_LINKS = ("udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540")  # like PX4 SITL: GCS and offboard API
MAX_CATCH_UP_S = 0.05  # simulation time run back to back after a stall, at most (5 ticks at 100 Hz)


def pace(due_wall_s: float, now_wall_s: float, speedup: float) -> tuple[float, float]:
    """(how long to wait before the next tick, how far to slip the schedule), both in wall seconds.

    ``due_wall_s`` is when the next tick is due on the schedule. A loop behind its schedule by more than
    ``MAX_CATCH_UP_S`` of simulation time slips the schedule so that it is exactly that far behind.
    """
    delay = due_wall_s - now_wall_s
    if delay >= 0.0:
        return delay, 0.0
    allowed = MAX_CATCH_UP_S / speedup
    return 0.0, max(0.0, -delay - allowed)


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` (JSON has no Infinity or NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(item) for item in value]
    return value


def json_line(record: dict[str, Any]) -> str:
    """One flight-log record as strict JSON (non-finite numbers become ``null``)."""
    return json.dumps(_finite(record), separators=(",", ":"), allow_nan=False)


class Simulator:
    """A vehicle served on one or more MAVLink links; ``run`` blocks until stopped or ``duration_s`` elapses."""

    def __init__(
        self,
        scenario: SimScenario,
        links: Sequence[LinkSpec],
        *,
        speedup: float = 1.0,
        tick_hz: float = 100.0,
        log_path: str | Path | None = None,
    ) -> None:
        if not 0.01 <= speedup <= 1000.0:
            raise ValueError(f"speedup: must be in [0.01, 1000], got {speedup!r}")
        if not links:
            raise ValueError("links: at least one MAVLink link is required")
        self.autopilot = Autopilot(scenario, tick_hz=tick_hz)
        self.speedup = speedup
        self.stop_event = threading.Event()
        self.lock = threading.Lock()  # held while a tick runs, so tests can inspect a consistent state
        self._endpoints: list[Endpoint] = []
        self._listeners: list[Listener] = []
        self._next_id = 0
        self._log_file: IO[str] | None = None
        self.history: deque[dict[str, Any]] = deque(maxlen=10_000)  # recent events, for tests and inspection
        try:
            for spec in links:
                opened = open_link(spec, self._next_id)
                if isinstance(opened, Listener):
                    self._listeners.append(opened)
                else:
                    self._endpoints.append(opened)
                self._next_id += 1
            if log_path is not None:
                self._log_file = Path(log_path).open("w", encoding="utf-8")  # noqa: SIM115 (lives as long as the simulator)
        except BaseException:
            self.close()
            raise

    @property
    def addresses(self) -> list[str]:
        """Where the vehicle is reachable (for the CLI to print); udpin/tcpin with the bound port."""
        found = []
        for endpoint in self._endpoints:
            if endpoint.kind == "udpin":
                host, port = endpoint.sock.getsockname()[:2]
                found.append(f"udpin:{host}:{port}")
            elif endpoint.kind == "udpout":
                found.append(endpoint.spec.url)
        for listener in self._listeners:
            host, port = listener.sock.getsockname()[:2]
            found.append(f"tcpin:{host}:{port}")
        return found

    def _send(self, outgoing: list[Outgoing]) -> None:
        for item in outgoing:
            for endpoint in self._endpoints:
                if item.link_id is None or item.link_id == endpoint.link_id:
                    endpoint.send(item.msg)

    def _receive(self) -> None:
        for listener in self._listeners:
            for endpoint in listener.accept(self._next_id):
                self._endpoints.append(endpoint)
                self._next_id += 1
                log.info("tcp client connected: %s", endpoint.peers)
        self._endpoints = [e for e in self._endpoints if not e.closed]
        ap = self.autopilot
        for endpoint in list(self._endpoints):
            for msg in endpoint.receive():
                self._send(ap.on_message(msg, ap.t_s, endpoint.link_id))

    def _write_log(self) -> None:
        ap = self.autopilot
        self.history.extend(ap.events)
        if self._log_file is not None:
            for record in [*ap.events, *ap.records]:
                self._log_file.write(json_line(record) + "\n")
        ap.events.clear()
        ap.records.clear()

    def tick(self) -> None:
        """One simulation tick: receive, step, send, log."""
        with self.lock:
            self._receive()
            ap = self.autopilot
            self._send(ap.on_tick(ap.t_s + ap.dt_s))
            self._write_log()

    def run(self, duration_s: float | None = None) -> None:
        """Run until ``stop()`` (or SIGINT/SIGTERM via the CLI) or until ``duration_s`` of simulation time."""
        ap = self.autopilot
        start_wall, start_sim = time.monotonic(), ap.t_s
        while not self.stop_event.is_set():
            if duration_s is not None and ap.t_s - start_sim >= duration_s - 1e-9:
                break
            self.tick()
            delay, slip = pace(start_wall + (ap.t_s - start_sim) / self.speedup, time.monotonic(), self.speedup)
            start_wall += slip
            if delay > 0:
                self.stop_event.wait(delay)

    def stop(self) -> None:
        self.stop_event.set()

    def close(self) -> None:
        for endpoint in self._endpoints:
            endpoint.close()
        for listener in self._listeners:
            listener.close()
        self._endpoints, self._listeners = [], []
        if self._log_file is not None:
            self._write_log()
            self._log_file.close()
            self._log_file = None

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
