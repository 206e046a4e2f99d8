"""The service's ``offboard-apf`` flights: ``msf-gcs fly``'s ground loop run over the vehicle's existing link.

An :class:`OffboardRun` builds the ``FlightController`` (the plan, the ``apf`` avoider) and runs its
``FlightLoop`` in a **thread of its own with its own event loop**, connected to the service's ``VehicleLink``
by :class:`~msf_gcs.flight.bridge.LinkTransport` (no second connection to the vehicle). So the avoider's steps
and re-plans (numba, holding the GIL for a step at a time) never sit in the service's event loop between two
requests, and a slow request never delays a control tick; only the sends themselves are handed to the link's
loop. Everything the flight reports (its events, a status every ``status_period_s``, and at the end the outcome
and ``flight_summary``) is posted to the service's loop through ``post``, in order.

Stopping (:meth:`OffboardRun.stop`, the service's abort) is the controller's operator stop: streaming ends and
Hold is commanded (the caller commands Hold first while the setpoints still flow, then RTL).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from msf_gcs.flight import FlightConfig, FlightController, FlightLoop, FlightPlan, flight_summary
from msf_gcs.flight.avoiders import make_avoider
from msf_gcs.flight.bridge import LinkTransport
from vehicle_link import VehicleLink

__all__ = ["OffboardDone", "OffboardRun", "OffboardStatus"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OffboardStatus:
    """The controller's live view (``FlightController.status``)."""

    status: dict[str, Any]


@dataclass(frozen=True)
class OffboardDone:
    """The end of a run: the outcome code and reason, and the flight summary (``None`` if it never started)."""

    code: int
    reason: str
    summary: dict[str, Any] | None


class OffboardRun:
    """One offboard flight of ``plan_doc`` over ``link`` (see the module docstring)."""

    def __init__(
        self,
        link: VehicleLink,
        plan_doc: dict[str, Any],
        post: Callable[[Any], None],
        *,
        avoider: str = "apf",
        rate_hz: float = 20.0,
        status_period_s: float = 0.5,
        name: str = "offboard-flight",
    ) -> None:
        self._link = link
        self._doc = plan_doc
        self._post_item = post
        self._avoider = avoider
        self._rate_hz = rate_hz
        self._status_period_s = status_period_s
        self._link_loop = asyncio.get_running_loop()
        self._thread = threading.Thread(target=self._main, name=name, daemon=True)
        self._flight_loop: asyncio.AbstractEventLoop | None = None
        self._stop_event: asyncio.Event | None = None
        self._stop_wanted = threading.Event()
        self._finished = asyncio.Event()  # on the link's loop
        self.controller: FlightController | None = None

    def start(self) -> None:
        self._thread.start()

    async def stop(self, timeout_s: float = 15.0) -> None:
        """Stop streaming, command Hold (the controller's stop) and wait for the thread to finish."""
        self._stop_wanted.set()
        loop, event = self._flight_loop, self._stop_event
        if loop is not None and event is not None:
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(event.set)
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._finished.wait(), timeout_s)

    # -- the flight's thread ------------------------------------------------------------------------------------

    def _post(self, item: Any) -> None:
        with contextlib.suppress(RuntimeError):  # the service's loop is gone (shutdown)
            self._link_loop.call_soon_threadsafe(self._post_item, item)

    def _main(self) -> None:
        done = OffboardDone(code=1, reason="the flight loop did not finish", summary=None)
        try:
            done = asyncio.run(self._fly())
        except Exception as error:  # a bug must end this flight, not the service
            _log.exception("offboard flight failed")
            done = OffboardDone(code=1, reason=f"internal error: {error}", summary=None)
        finally:
            self._post(done)
            with contextlib.suppress(RuntimeError):
                self._link_loop.call_soon_threadsafe(self._finished.set)

    def _build(self) -> FlightController:
        plan = FlightPlan.from_document(self._doc)
        config = FlightConfig(
            rate_hz=self._rate_hz,
            system_id=self._link.config.system_id,
            component_id=self._link.config.component_id,
        )
        # re-plans in a worker process: a control tick never waits for one (the stream keeps its rate)
        return FlightController(plan, make_avoider(self._avoider, plan, replans="process"), config)

    async def _fly(self) -> OffboardDone:
        self._flight_loop = asyncio.get_running_loop()
        self._stop_event = asyncio.Event()
        try:
            controller = self._build()  # here, not on the service's loop: the numba kernels load now
        except ValueError as error:
            return OffboardDone(code=2, reason=str(error), summary=None)
        self.controller = controller
        transport = LinkTransport(self._link, self._link_loop)
        await transport.open()
        loop = FlightLoop(transport, controller)
        loop.subscribe(self._post)
        if self._stop_wanted.is_set():
            self._stop_event.set()
        await loop.start()
        reporter = asyncio.create_task(self._report(loop))
        waiter = asyncio.create_task(loop.wait())
        stopper = asyncio.create_task(self._stop_event.wait())
        try:
            await asyncio.wait({waiter, stopper}, return_when=asyncio.FIRST_COMPLETED)
            outcome = await loop.stop() if not waiter.done() else waiter.result()
        finally:
            for task in (reporter, waiter, stopper):
                task.cancel()
            await asyncio.gather(reporter, waiter, stopper, return_exceptions=True)
            await loop.close()
        self._post(OffboardStatus(controller.status()))
        return OffboardDone(code=outcome.code, reason=outcome.reason, summary=flight_summary(controller))

    async def _report(self, loop: FlightLoop) -> None:
        while True:
            await asyncio.sleep(self._status_period_s)
            self._post(OffboardStatus(loop.status()))


# The controller's phases and outcome codes as the service's flight states (``msf_gcs.flights.FLIGHT_STATES``).
_PHASE_STATES = {"arm": "arming", "takeoff": "airborne", "prestream": "airborne", "offboard": "airborne",
                 "follow": "airborne", "land": "landing"}  # fmt: skip
_ORDER = ("created", "arming", "airborne", "landing")


def state_of_phase(current: str, phase: str) -> str | None:
    """The flight state a controller phase moves ``current`` to, or None (no change; states never go back)."""
    target = _PHASE_STATES.get(phase)
    if target is None or current not in _ORDER or _ORDER.index(target) <= _ORDER.index(current):
        return None
    return target


def state_of_outcome(code: int) -> str:
    """0 landed at the goal; 6 the vehicle left OFFBOARD (someone, or its failsafe, changed the mode): preempted;
    130 stopped by the operator: aborted; anything else failed."""
    return {0: "landed", 6: "preempted", 130: "aborted"}.get(code, "failed")
