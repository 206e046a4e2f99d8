"""``FlightLoop``: the async runner of a ``FlightController`` over a ``vehicle_link`` transport.

    loop = FlightLoop(MavutilTransport("udpin:0.0.0.0:14540"), controller)
    loop.subscribe(print)            # FlightEvent callbacks: phases, avoider events, collisions, the outcome
    await loop.start()
    outcome = await loop.wait()      # or: await loop.stop() (operator stop: streaming ends, Hold commanded)

Two tasks: a reader feeds every received message to the controller; a ticker wakes at the controller's next
control tick (on the vehicle's clock, converted to local time, so a simulator at ``--speedup 10`` is served ten
times as often in wall time), at least every ``max_sleep_s``. The loop owns and closes the transport (and the
avoider's re-plan worker). A control tick never waits for a re-plan: give it an avoider with a worker
(``make_avoider(..., replans="process")``), which keeps streaming while the worker plans.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from typing import Any

from msf_gcs.flight.controller import FlightController, FlightEvent, FlightOutcome
from vehicle_link import Transport, TransportClosed

__all__ = ["FlightLoop"]

log = logging.getLogger(__name__)


class FlightLoop:
    """Run one flight (see the module docstring); reusable from the CLI and the REST service."""

    def __init__(
        self,
        transport: Transport,
        controller: FlightController,
        *,
        clock: Callable[[], float] = time.monotonic,
        max_sleep_s: float = 0.02,
    ) -> None:
        self.transport = transport
        self.controller = controller
        self._clock = clock
        self._max_sleep_s = max_sleep_s
        self._tasks: list[asyncio.Task[None]] = []
        self._done = asyncio.Event()
        self._subscribers: list[Callable[[FlightEvent], None]] = []
        self._closed = False

    def subscribe(self, callback: Callable[[FlightEvent], None]) -> None:
        """Call ``callback`` for every flight event (from the loop's task; keep it quick)."""
        self._subscribers.append(callback)

    @property
    def outcome(self) -> FlightOutcome | None:
        return self.controller.outcome

    def status(self) -> dict[str, Any]:
        return self.controller.status()

    async def start(self) -> None:
        if self._tasks:
            return
        self._send(self.controller.start(self._clock()))
        self._publish()
        self._tasks = [asyncio.create_task(self._reader()), asyncio.create_task(self._ticker())]

    async def wait(self, timeout_s: float | None = None) -> FlightOutcome:
        """Wait for the flight's outcome, then close; raises ``TimeoutError`` after ``timeout_s``."""
        await asyncio.wait_for(self._done.wait(), timeout_s)
        await self.close()
        assert self.controller.outcome is not None
        return self.controller.outcome

    async def stop(self, timeout_s: float = 10.0) -> FlightOutcome:
        """The operator's stop: no more setpoints, Hold commanded; returns the outcome (code 130)."""
        self._send(self.controller.stop(self._clock()))
        self._publish()
        try:
            return await self.wait(timeout_s)
        except TimeoutError:
            await self.close()
            return self.controller.outcome or FlightOutcome(code=130, reason="stopped; Hold not confirmed")

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for task in self._tasks:
            if task is not asyncio.current_task():
                task.cancel()
        for task in self._tasks:
            if task is not asyncio.current_task():
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        self.transport.close()
        close = getattr(self.controller.avoider, "close", None)  # its re-plan worker, if it has one
        if close is not None:
            close()

    # -- machinery --------------------------------------------------------------------------------------------

    def _send(self, messages: list[Any]) -> None:
        for msg in messages:
            self.transport.send(msg)

    def _publish(self) -> None:
        events, self.controller.events = self.controller.events, []
        for event in events:
            for callback in self._subscribers:
                try:
                    callback(event)
                except Exception:
                    log.exception("flight event subscriber failed")
        if self.controller.outcome is not None:
            self._done.set()

    async def _reader(self) -> None:
        while True:
            try:
                msg = await self.transport.recv()
            except TransportClosed:
                return
            self._send(self.controller.on_message(msg, self._clock()))
            self._publish()

    async def _ticker(self) -> None:
        while not self._done.is_set():
            now = self._clock()
            self._send(self.controller.on_tick(now))
            self._publish()
            wake = self.controller.next_wakeup(self._clock())
            await asyncio.sleep(min(max(wake - self._clock(), 0.0), self._max_sleep_s))
