"""A small PX4-style vehicle for tests: heartbeat, mission protocol (vehicle side), command ACKs.

Written for the tests from the behaviour in ``../shared/VEHICLE.md`` (re-request after ``rerequest_s`` of silence,
abort after 5 s, the stored mission replaced only after the last item, the final ACK re-sent when the last item
arrives again). It is deliberately independent of ``vehicle_link``'s state machines; it shares only the transport.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field
from typing import Any

from vehicle_link.mavlink import dialect
from vehicle_link.transport import Transport, TransportClosed


@dataclass
class FakeVehicle:
    transport: Transport
    rerequest_s: float = 0.25
    abort_after_s: float = 5.0
    heartbeat_s: float = 0.2
    max_items: int = 20000
    reject_result: int | None = None  # answer every upload's MISSION_COUNT with this MISSION_ACK result
    ignore_commands: bool = False
    stored: list[Any] = field(default_factory=list)
    uploads_completed: int = 0
    items_received: int = 0
    requests_sent: int = 0
    commands: list[int] = field(default_factory=list)
    command_params: list[tuple[float, ...]] = field(default_factory=list)
    setpoints: list[Any] = field(default_factory=list)
    heartbeats_on: bool = True
    _incoming: list[Any] | None = None
    _count: int = 0
    _partner: tuple[int, int] = (0, 0)
    _last_rx_s: float = 0.0
    _last_tx_s: float = 0.0
    _tasks: list[asyncio.Task[None]] = field(default_factory=list)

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

    def _send(self, msg: Any) -> None:
        self.transport.send(msg)

    def _request(self, seq: int) -> None:
        self.requests_sent += 1
        self._last_tx_s = time.monotonic()
        self._send(dialect.MAVLink_mission_request_int_message(*self._partner, seq, 0))

    def _ack(self, result: int, mission_type: int = 0) -> None:
        self._send(dialect.MAVLink_mission_ack_message(*self._partner, result, mission_type))

    async def _ticker(self) -> None:
        next_heartbeat = 0.0
        while True:
            now = time.monotonic()
            if now >= next_heartbeat and self.heartbeats_on:
                next_heartbeat = now + self.heartbeat_s
                self._send(dialect.MAVLink_heartbeat_message(2, 12, 1 | 4 | 8 | 16, 50593792, 3, 3))
            if self._incoming is not None:
                if now - self._last_rx_s > self.abort_after_s:
                    self._incoming = None  # abort: the stored mission stays untouched
                elif now - self._last_tx_s > self.rerequest_s:
                    self._request(len(self._incoming))
            await asyncio.sleep(min(self.rerequest_s, self.heartbeat_s) / 4)

    async def _reader(self) -> None:
        while True:
            try:
                msg = await self.transport.recv()
            except TransportClosed:
                return
            if getattr(msg, "target_system", 1) not in (0, 1):
                continue
            handler = getattr(self, "_on_" + msg.get_type().lower(), None)
            if handler is not None:
                handler(msg)

    def _on_mission_count(self, msg: Any) -> None:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        self._last_rx_s = time.monotonic()
        if self.reject_result is not None:
            self._ack(self.reject_result)
            return
        if msg.count > self.max_items:
            self._ack(4)  # NO_SPACE
            return
        if msg.count == 0:
            self.stored = []
            self._ack(0)
            return
        if self._incoming is None or self._count != msg.count or len(self._incoming) == 0:
            self._incoming, self._count = [], msg.count
        self._request(len(self._incoming))

    def _on_mission_item_int(self, msg: Any) -> None:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if self._incoming is None:
            if self.stored and msg.seq == len(self.stored) - 1:
                self._ack(0)  # the last item again: our ACK was lost
            return
        if msg.seq != len(self._incoming):
            return
        self._last_rx_s = time.monotonic()
        self.items_received += 1
        self._incoming.append(msg)
        if len(self._incoming) < self._count:
            self._request(len(self._incoming))
            return
        self.stored, self._incoming = self._incoming, None
        self.uploads_completed += 1
        self._ack(0)

    def _on_mission_request_list(self, msg: Any) -> None:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        self._send(dialect.MAVLink_mission_count_message(*self._partner, len(self.stored), msg.mission_type))

    def _on_mission_request_int(self, msg: Any) -> None:
        if msg.seq < len(self.stored):
            item = self.stored[msg.seq]
            self._send(
                dialect.MAVLink_mission_item_int_message(
                    msg.get_srcSystem(), msg.get_srcComponent(), item.seq, item.frame, item.command, 0,
                    item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z,
                    0,
                )
            )  # fmt: skip

    def _on_mission_clear_all(self, msg: Any) -> None:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        self.stored = []
        self._ack(0, msg.mission_type)

    def _on_set_position_target_local_ned(self, msg: Any) -> None:
        self.setpoints.append(msg)

    def _on_command_long(self, msg: Any) -> None:
        self.commands.append(int(msg.command))
        self.command_params.append((msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7))
        if self.ignore_commands:
            return
        self._send(
            dialect.MAVLink_command_ack_message(msg.command, 0, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
