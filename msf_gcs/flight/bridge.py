"""``LinkTransport``: a ``vehicle_link`` transport over a running ``VehicleLink``, for a ``FlightLoop`` on another
thread's event loop (or the same one).

The service already holds one ``VehicleLink`` per vehicle; an offboard flight must not open a second connection
(a second system on the vehicle's link, a second heartbeat, a port already taken). The bridge listens to the link
(``VehicleLink.add_listener``: every message the link accepts, before its own machines) and hands each message to
the flight's loop with ``call_soon_threadsafe``; what the flight sends goes back to the link's loop the same way
and out through ``VehicleLink.send`` (one encoder, one sequence counter). Outgoing HEARTBEATs are dropped: the
link sends its own, with the same ids.

    bridge = LinkTransport(link, link_loop)       # made on the link's loop
    # on the flight's loop:
    await bridge.open()
    loop = FlightLoop(bridge, controller)         # the FlightLoop closes it: the listener is removed
"""

from __future__ import annotations

import asyncio
import contextlib
from collections import deque
from collections.abc import Callable
from typing import Any

from vehicle_link import TransportClosed, VehicleLink

__all__ = ["LinkTransport"]

_CLOSED = object()


class LinkTransport:
    """A :class:`vehicle_link.Transport` over ``link`` (running on ``link_loop``); see the module docstring."""

    def __init__(
        self,
        link: VehicleLink,
        link_loop: asyncio.AbstractEventLoop,
        *,
        drop_outgoing: frozenset[str] = frozenset({"HEARTBEAT"}),
    ) -> None:
        self._link = link
        self._link_loop = link_loop
        self._drop = drop_outgoing
        self._loop: asyncio.AbstractEventLoop | None = None
        self._inbox: asyncio.Queue[Any] | None = None
        self._remove: Callable[[], None] | None = None
        self._closed = False
        self._arrived: deque[Any] = deque()  # appended on the link's loop, drained on the flight's
        self._arrival_wake = False
        self._outgoing: deque[Any] = deque()  # appended on the flight's loop, sent on the link's
        self._send_wake = False
        self.sent = 0
        self.received = 0

    async def open(self) -> None:
        """Bind to the running (flight) loop and start listening to the link."""
        self._loop = asyncio.get_running_loop()
        self._inbox = asyncio.Queue()
        registered = asyncio.Event()
        flight_loop = self._loop

        def register() -> None:
            self._remove = self._link.add_listener(self._on_link_message)
            flight_loop.call_soon_threadsafe(registered.set)

        self._link_loop.call_soon_threadsafe(register)
        await registered.wait()

    # Messages cross between the loops in batches: one wake-up (a write to the other loop's self-pipe) per batch,
    # not per message; at --speedup 10 LOCAL_POSITION_NED alone arrives 500 times a second. The flag is cleared
    # before a batch is drained, so a message appended meanwhile is either in this batch or schedules the next.

    def _on_link_message(self, msg: Any) -> None:
        """On the link's loop: forward one message to the flight's loop."""
        if self._closed or self._loop is None:
            return
        self._arrived.append(msg)
        if not self._arrival_wake:
            self._arrival_wake = True
            with contextlib.suppress(RuntimeError):  # the flight's loop has just closed
                self._loop.call_soon_threadsafe(self._deliver)

    def _deliver(self) -> None:
        """On the flight's loop."""
        self._arrival_wake = False
        assert self._inbox is not None
        while self._arrived and not self._closed:
            self._inbox.put_nowait(self._arrived.popleft())

    def send(self, msg: Any) -> None:
        if self._closed or msg.get_type() in self._drop:
            return
        self.sent += 1
        self._outgoing.append(msg)
        if not self._send_wake:
            self._send_wake = True
            with contextlib.suppress(RuntimeError):  # the service is shutting down
                self._link_loop.call_soon_threadsafe(self._transmit)

    def _transmit(self) -> None:
        """On the link's loop."""
        self._send_wake = False
        while self._outgoing:
            self._link.send(self._outgoing.popleft())

    async def recv(self) -> Any:
        if self._inbox is None:
            raise TransportClosed
        msg = await self._inbox.get()
        if msg is _CLOSED:
            self._inbox.put_nowait(_CLOSED)
            raise TransportClosed
        self.received += 1
        return msg

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._inbox is not None:
            self._inbox.put_nowait(_CLOSED)
        remove = self._remove
        if remove is not None:
            with contextlib.suppress(RuntimeError):
                self._link_loop.call_soon_threadsafe(remove)
