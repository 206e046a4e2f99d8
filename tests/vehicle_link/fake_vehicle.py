"""A small PX4-style vehicle for tests: :class:`VehicleModel` driven by asyncio over a transport, plus HEARTBEAT."""

from __future__ import annotations

import asyncio
import contextlib
import time
from typing import Any

from tests.vehicle_link.vehicle_model import VehicleModel
from vehicle_link.mavlink import dialect
from vehicle_link.transport import Transport, TransportClosed

_HOLD = 50593792


class FakeVehicle(VehicleModel):
    """``async with FakeVehicle(transport, rerequest_s=...) as vehicle``; the model's fields stay readable."""

    def __init__(self, transport: Transport, *, heartbeat_s: float = 0.2, **options: Any) -> None:
        super().__init__(**options)
        self.transport = transport
        self.heartbeat_s = heartbeat_s
        self.heartbeats_on = True
        self._tasks: list[asyncio.Task[None]] = []

    async def __aenter__(self) -> FakeVehicle:
        self._tasks = [asyncio.create_task(self._reader()), asyncio.create_task(self._ticker())]
        return self

    async def __aexit__(self, *exc: object) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self.transport.close()

    def _send_all(self, messages: list[Any]) -> None:
        for msg in messages:
            self.transport.send(msg)

    async def _ticker(self) -> None:
        next_heartbeat = 0.0
        while True:
            now = time.monotonic()
            if now >= next_heartbeat and self.heartbeats_on:
                next_heartbeat = now + self.heartbeat_s
                self._send_all([dialect.MAVLink_heartbeat_message(2, 12, 1 | 4 | 8 | 16, _HOLD, 3, 3)])
            self._send_all(self.on_tick(now))
            await asyncio.sleep(min(self.rerequest_s, self.heartbeat_s) / 4)

    async def _reader(self) -> None:
        while True:
            try:
                msg = await self.transport.recv()
            except TransportClosed:
                return
            self._send_all(self.on_message(msg, time.monotonic()))
