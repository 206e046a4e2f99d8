"""The vehicle side of the mission protocol and commands as a sans-I/O model, PX4-style, for tests.

Written from the behaviour in ``../shared/VEHICLE.md``: on MISSION_COUNT request seq 0 (again if the COUNT repeats),
re-request after ``rerequest_s`` of silence, abort after ``abort_after_s`` without anything (the stored mission
untouched), ignore items with the wrong seq, store the mission only after the last item, ACK it, and ACK again when
the last item arrives again. Download: COUNT on REQUEST_LIST, each REQUEST_INT answered as asked. Independent of
``vehicle_link``'s state machines (it only uses the pymavlink dialect).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from vehicle_link.mavlink import dialect


@dataclass
class VehicleModel:
    rerequest_s: float = 0.25
    abort_after_s: float = 5.0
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
    _incoming: list[Any] | None = None
    _count: int = 0
    _partner: tuple[int, int] = (0, 0)
    _last_rx_s: float = 0.0
    _last_tx_s: float = 0.0

    def on_tick(self, now_s: float) -> list[Any]:
        if self._incoming is None:
            return []
        if now_s - self._last_rx_s > self.abort_after_s:
            self._incoming = None  # abort: the stored mission stays untouched
            return []
        if now_s - self._last_tx_s > self.rerequest_s:
            return [self._request(len(self._incoming), now_s)]
        return []

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if getattr(msg, "target_system", 1) not in (0, 1):
            return []
        handler = getattr(self, "_on_" + msg.get_type().lower(), None)
        if handler is None:
            return []
        out: list[Any] = handler(msg, now_s)
        return out

    def _request(self, seq: int, now_s: float) -> Any:
        self.requests_sent += 1
        self._last_tx_s = now_s
        return dialect.MAVLink_mission_request_int_message(*self._partner, seq, 0)

    def _ack(self, result: int, mission_type: int = 0) -> Any:
        return dialect.MAVLink_mission_ack_message(*self._partner, result, mission_type)

    def _on_mission_count(self, msg: Any, now_s: float) -> list[Any]:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        self._last_rx_s = now_s
        if self.reject_result is not None:
            return [self._ack(self.reject_result)]
        if msg.count > self.max_items:
            return [self._ack(4)]  # NO_SPACE
        if msg.count == 0:
            self.stored = []
            return [self._ack(0)]
        if self._incoming is None or self._count != msg.count or len(self._incoming) == 0:
            self._incoming, self._count = [], msg.count
        return [self._request(len(self._incoming), now_s)]

    def _on_mission_item_int(self, msg: Any, now_s: float) -> list[Any]:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if self._incoming is None:
            if self.stored and msg.seq == len(self.stored) - 1:
                return [self._ack(0)]  # the last item again: our ACK was lost
            return []
        if msg.seq != len(self._incoming):
            return []
        self._last_rx_s = now_s
        self.items_received += 1
        self._incoming.append(msg)
        if len(self._incoming) < self._count:
            return [self._request(len(self._incoming), now_s)]
        self.stored, self._incoming = self._incoming, None
        self.uploads_completed += 1
        return [self._ack(0)]

    def _on_mission_request_list(self, msg: Any, now_s: float) -> list[Any]:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        return [dialect.MAVLink_mission_count_message(*self._partner, len(self.stored), msg.mission_type)]

    def _on_mission_request_int(self, msg: Any, now_s: float) -> list[Any]:
        if msg.seq >= len(self.stored):
            return []
        item = self.stored[msg.seq]
        return [
            dialect.MAVLink_mission_item_int_message(
                msg.get_srcSystem(), msg.get_srcComponent(), item.seq, item.frame, item.command, 0,
                item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, 0,
            )
        ]  # fmt: skip

    def _on_mission_clear_all(self, msg: Any, now_s: float) -> list[Any]:
        self._partner = (msg.get_srcSystem(), msg.get_srcComponent())
        self.stored = []
        return [self._ack(0, msg.mission_type)]

    def _on_set_position_target_local_ned(self, msg: Any, now_s: float) -> list[Any]:
        self.setpoints.append(msg)
        return []

    def _on_command_long(self, msg: Any, now_s: float) -> list[Any]:
        self.commands.append(int(msg.command))
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.command_params.append(params)
        if self.ignore_commands:
            return []
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        return [dialect.MAVLink_command_ack_message(msg.command, 0, 0, 0, *src)]
