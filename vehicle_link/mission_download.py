"""Mission download (ground side of the MAVLink mission protocol), as a sans-I/O state machine.

Reference: https://mavlink.io/en/services/mission.html (download) and MAVSDK's
``mavlink_mission_transfer_client.cpp``. Robust on lossy links: MISSION_REQUEST_LIST is re-sent every ``retry_s``
until MISSION_COUNT arrives, each outstanding MISSION_REQUEST_INT every ``request_retry_s`` until its item arrives;
duplicates are dropped and each seq is stored once, the result in order; the transfer gives up after
``inactivity_timeout_s`` of silence. With ``window`` > 1 up to that many requests are outstanding at once (as
MAVProxy pipelines five), items inside the window are kept whatever order they arrive in; items outside it are
ignored. ``window`` 1 is strict stop-and-wait. The final MISSION_ACK ACCEPTED is sent once: a vehicle that
misses it times out on its own, and the items are already complete.
"""

from __future__ import annotations

import enum
import logging
from typing import Any

from vehicle_link.errors import MissionCancelled, MissionError, MissionRejected, MissionTimeout
from vehicle_link.mavlink import dialect, is_from, is_to_us
from vehicle_link.mission_item import MissionItem, MissionType, item_from_message
from vehicle_link.transfer import Peer, TransferOutcome, TransferStats, TransferTimings

__all__ = ["MissionDownload"]

_log = logging.getLogger(__name__)

_ACCEPTED = 0
_CANCELLED = 15


class _Stage(enum.Enum):
    IDLE = "not started"
    LIST = "waiting for MISSION_COUNT"
    ITEMS = "receiving items"
    DONE = "done"


class MissionDownload:
    """Download the vehicle's plan of ``mission_type``; ``outcome.items`` holds it when done."""

    def __init__(
        self,
        *,
        peer: Peer,
        mission_type: int = MissionType.MISSION,
        timings: TransferTimings | None = None,
        window: int = 1,
    ) -> None:
        if not 1 <= window <= 64:
            raise ValueError(f"window must be in [1, 64], got {window}")
        self._window = window
        self._pending: dict[int, MissionItem] = {}
        self._requested_s: dict[int, float] = {}
        self._peer = peer
        self._mission_type = int(mission_type)
        self._timings = timings or TransferTimings()
        self._stage = _Stage.IDLE
        self._count = 0
        self._items: list[MissionItem] = []
        self._last_heard_s = 0.0
        self._last_sent_s = 0.0
        self._outcome: TransferOutcome | None = None
        self.stats = TransferStats(mission_type=self._mission_type)

    @property
    def outcome(self) -> TransferOutcome | None:
        """None while the transfer runs, then its :class:`TransferOutcome` (``items`` on success)."""
        return self._outcome

    @property
    def stage(self) -> str:
        return self._stage.value

    def start(self, now_s: float) -> list[Any]:
        """Begin: the MISSION_REQUEST_LIST to send now."""
        if self._stage is not _Stage.IDLE:
            raise RuntimeError("download already started")
        self._stage = _Stage.LIST
        self._last_heard_s = now_s
        self.stats.started_s = now_s
        return [self._send(self._list_message(), now_s)]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Feed one received message; returns the messages to send in reply."""
        if self._stage in (_Stage.IDLE, _Stage.DONE) or not self._belongs(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            return self._on_count(int(msg.count), now_s)
        if kind == "MISSION_ITEM_INT":
            return self._on_item(msg, now_s)
        if kind == "MISSION_ACK":
            self._on_ack(int(msg.type), now_s)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Advance the clock: re-request what has not arrived, or give up after the inactivity deadline."""
        if self._stage in (_Stage.IDLE, _Stage.DONE):
            return []
        if now_s - self._last_heard_s >= self._timings.inactivity_timeout_s:
            self._finish(
                MissionTimeout(self._stage.value, self._timings.inactivity_timeout_s, self._mission_type), now_s
            )
            return []
        if self._stage is _Stage.LIST:
            if now_s - self._last_sent_s < self._timings.retry_s:
                return []
            self.stats.resends += 1
            return [self._send(self._list_message(), now_s)]
        late = [
            seq
            for seq, sent_s in self._requested_s.items()
            if now_s - sent_s >= self._timings.request_retry_s and seq not in self._pending
        ]
        self.stats.resends += len(late)
        return [self._request(seq, now_s) for seq in sorted(late)]

    def cancel(self, now_s: float) -> list[Any]:
        """Abort: the OPERATION_CANCELLED ACK to send (nothing if the transfer has already ended)."""
        if self._stage in (_Stage.IDLE, _Stage.DONE):
            return []
        self._finish(MissionCancelled(by_vehicle=False, mission_type=self._mission_type), now_s)
        return [self._send(self._ack_message(_CANCELLED), now_s)]

    def _belongs(self, msg: Any) -> bool:
        peer = self._peer
        if not is_from(msg, peer.target_system, peer.target_component):
            return False
        if not is_to_us(msg, peer.own_system, peer.own_component):
            return False
        return int(getattr(msg, "mission_type", 0)) == self._mission_type

    def _on_count(self, count: int, now_s: float) -> list[Any]:
        if self._stage is not _Stage.LIST:
            self.stats.duplicates_received += 1
            return []
        self._last_heard_s = now_s
        self._count = count
        self.stats.total = count
        if count == 0:
            self._finish(None, now_s)
            return [self._send(self._ack_message(_ACCEPTED), now_s)]
        self._stage = _Stage.ITEMS
        return self._fill_window(now_s)

    def _on_item(self, msg: Any, now_s: float) -> list[Any]:
        seq = int(msg.seq)
        expected = len(self._items)
        if self._stage is not _Stage.ITEMS or seq < expected or seq in self._pending:
            self.stats.duplicates_received += 1
            return []
        if seq >= min(expected + self._window, self._count):
            self.stats.ignored += 1
            return []
        self._last_heard_s = now_s
        self._pending[seq] = item_from_message(msg)
        while len(self._items) in self._pending:
            self._requested_s.pop(len(self._items), None)
            self._items.append(self._pending.pop(len(self._items)))
        self.stats.done = len(self._items)
        if len(self._items) < self._count:
            return self._fill_window(now_s)
        self._finish(None, now_s)
        return [self._send(self._ack_message(_ACCEPTED), now_s)]

    def _fill_window(self, now_s: float) -> list[Any]:
        """Request every seq of the window not yet requested."""
        expected = len(self._items)
        wanted = range(expected, min(expected + self._window, self._count))
        return [
            self._request(seq, now_s) for seq in wanted if seq not in self._requested_s and seq not in self._pending
        ]

    def _request(self, seq: int, now_s: float) -> Any:
        self._requested_s[seq] = now_s
        return self._send(self._request_message(seq), now_s)

    def _on_ack(self, result: int, now_s: float) -> None:
        if result == _ACCEPTED:
            self.stats.ignored += 1  # a vehicle never ACKs a download; this one belongs to an earlier transfer
        elif result == _CANCELLED:
            self._finish(MissionCancelled(by_vehicle=True, mission_type=self._mission_type), now_s)
        else:
            self._finish(MissionRejected(result, self._mission_type), now_s)

    def _finish(self, error: MissionError | None, now_s: float) -> None:
        self._stage = _Stage.DONE
        self.stats.finished_s = now_s
        items = tuple(self._items) if error is None else ()
        self._outcome = TransferOutcome(error=error, items=items)

    def _list_message(self) -> Any:
        peer = self._peer
        return dialect.MAVLink_mission_request_list_message(
            peer.target_system, peer.target_component, self._mission_type
        )

    def _request_message(self, seq: int) -> Any:
        peer = self._peer
        return dialect.MAVLink_mission_request_int_message(
            peer.target_system, peer.target_component, seq, self._mission_type
        )

    def _ack_message(self, result: int) -> Any:
        peer = self._peer
        return dialect.MAVLink_mission_ack_message(
            peer.target_system, peer.target_component, result, self._mission_type
        )

    def _send(self, msg: Any, now_s: float) -> Any:
        self._last_sent_s = now_s
        self.stats.messages_sent += 1
        return msg
