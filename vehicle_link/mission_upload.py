"""Mission upload (ground side of the MAVLink mission protocol), as a sans-I/O state machine.

Reference: https://mavlink.io/en/services/mission.html (upload), and MAVSDK's
``mavlink_mission_transfer_client.cpp``, changed where it fails on lossy links (``../shared/VEHICLE.md``):

* MISSION_COUNT is re-sent every ``retry_s`` until the first MISSION_REQUEST(_INT) for seq 0 arrives (a request for
  another seq before that is a late one from an earlier transfer);
* every request is answered, duplicates and older sequence numbers included; requests beyond the count are ignored;
* after the last item has been sent it is re-sent every ``retry_s`` until the MISSION_ACK arrives (the vehicle
  re-sends its ACK when the last item arrives again; the final ACK is the packet most often lost);
* the transfer gives up after ``inactivity_timeout_s`` without a message that belongs to it, not after N retries;
* an ACCEPTED ACK is success only once the last item has been sent; before the first request it is a stale ACK of
  an earlier transfer and is ignored; between the first request and the last item it is a protocol error, unless
  the vehicle goes on requesting items: a reordering link can deliver the re-sent ACK of the transfer before
  (e.g. of a CLEAR_ALL we re-sent) after the first request, so the error is declared only when no request follows
  within ``inactivity_timeout_s / 2``;
* an ACK with any other result ends the transfer with :class:`MissionRejected` (``OPERATION_CANCELLED`` with
  :class:`MissionCancelled`); :meth:`MissionUpload.cancel` sends OPERATION_CANCELLED itself.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Sequence
from typing import Any

from vehicle_link.errors import MissionCancelled, MissionError, MissionProtocolError, MissionRejected, MissionTimeout
from vehicle_link.mavlink import dialect, is_from, is_to_us
from vehicle_link.mission_item import MissionItem, MissionType, item_to_message
from vehicle_link.transfer import Peer, TransferOutcome, TransferStats, TransferTimings

__all__ = ["MissionUpload"]

_log = logging.getLogger(__name__)

_ACCEPTED = 0
_CANCELLED = 15


class _Stage(enum.Enum):
    IDLE = "not started"
    COUNT = "waiting for the first request"
    ITEMS = "sending items"
    ACK = "waiting for the final ACK"
    DONE = "done"


class MissionUpload:
    """Upload ``items`` (seq 0..n-1, one mission type) to the vehicle described by ``peer``."""

    def __init__(
        self,
        items: Sequence[MissionItem],
        *,
        peer: Peer,
        mission_type: int = MissionType.MISSION,
        timings: TransferTimings | None = None,
    ) -> None:
        for index, item in enumerate(items):
            if item.seq != index:
                raise ValueError(f"items[{index}].seq must be {index}, got {item.seq}")
            if item.mission_type != mission_type:
                raise ValueError(f"items[{index}].mission_type must be {mission_type}, got {item.mission_type}")
        self._items = tuple(items)
        self._peer = peer
        self._mission_type = int(mission_type)
        self._timings = timings or TransferTimings()
        self._stage = _Stage.IDLE
        self._last_heard_s = 0.0
        self._last_sent_s = 0.0
        self._sent_once: set[int] = set()
        self._early_ack_s: float | None = None
        self._outcome: TransferOutcome | None = None
        self.stats = TransferStats(mission_type=self._mission_type, total=len(self._items))

    @property
    def outcome(self) -> TransferOutcome | None:
        """None while the transfer runs, then its :class:`TransferOutcome`."""
        return self._outcome

    @property
    def stage(self) -> str:
        return self._stage.value

    def start(self, now_s: float) -> list[Any]:
        """Begin the transfer: the MISSION_COUNT to send now."""
        if self._stage is not _Stage.IDLE:
            raise RuntimeError("upload already started")
        self._stage = _Stage.COUNT
        self._last_heard_s = now_s
        self.stats.started_s = now_s
        return [self._send(self._count_message(), now_s)]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Feed one received message; returns the messages to send in reply."""
        if self._stage in (_Stage.IDLE, _Stage.DONE) or not self._belongs(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(int(msg.seq), now_s)
        if kind == "MISSION_ACK":
            self._on_ack(int(msg.type), now_s)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Advance the clock: re-send or give up when the link has been silent."""
        if self._stage in (_Stage.IDLE, _Stage.DONE):
            return []
        if self._early_ack_s is not None and now_s - self._early_ack_s >= self._timings.inactivity_timeout_s / 2:
            detail = f"ACK before the last item (sent {len(self._sent_once)} of {len(self._items)})"
            self._finish(MissionProtocolError(detail, self._mission_type), now_s)
            return []
        if now_s - self._last_heard_s >= self._timings.inactivity_timeout_s:
            self._finish(
                MissionTimeout(self._stage.value, self._timings.inactivity_timeout_s, self._mission_type), now_s
            )
            return []
        if now_s - self._last_sent_s < self._timings.retry_s:
            return []
        if self._stage is _Stage.COUNT:
            self.stats.resends += 1
            return [self._send(self._count_message(), now_s)]
        if self._stage is _Stage.ACK:
            self.stats.resends += 1
            return [self._send(self._item_message(len(self._items) - 1), now_s)]
        return []  # while sending items the vehicle drives: it re-requests what it misses

    def cancel(self, now_s: float) -> list[Any]:
        """Abort the transfer: the OPERATION_CANCELLED ACK to send (nothing if it has already ended)."""
        if self._stage in (_Stage.IDLE, _Stage.DONE):
            return []
        self._finish(MissionCancelled(by_vehicle=False, mission_type=self._mission_type), now_s)
        ack = dialect.MAVLink_mission_ack_message(
            self._peer.target_system, self._peer.target_component, _CANCELLED, self._mission_type
        )
        return [self._send(ack, now_s)]

    def _belongs(self, msg: Any) -> bool:
        peer = self._peer
        if not is_from(msg, peer.target_system, peer.target_component):
            return False
        if not is_to_us(msg, peer.own_system, peer.own_component):
            return False
        return int(getattr(msg, "mission_type", 0)) == self._mission_type

    def _on_request(self, seq: int, now_s: float) -> list[Any]:
        if seq >= len(self._items):
            _log.debug("ignoring request for seq %d beyond the count %d", seq, len(self._items))
            self.stats.ignored += 1
            return []
        self._last_heard_s = now_s
        if self._early_ack_s is not None:
            _log.debug("the early ACK was stale: the vehicle still requests items")
            self._early_ack_s = None
        if seq in self._sent_once:
            self.stats.duplicates_received += 1
        else:
            self._sent_once.add(seq)
            self.stats.done = len(self._sent_once)
        if self._stage is _Stage.COUNT and seq != 0:
            # a vehicle starts every upload with seq 0: this is a late request of an earlier transfer. Answering is
            # harmless (a vehicle ignores wrong seqs), but the COUNT keeps being re-sent.
            return [self._send(self._item_message(seq), now_s)]
        if seq == len(self._items) - 1:
            self._stage = _Stage.ACK
        elif self._stage is _Stage.COUNT:
            self._stage = _Stage.ITEMS
        return [self._send(self._item_message(seq), now_s)]

    def _on_ack(self, result: int, now_s: float) -> None:
        if result == _ACCEPTED:
            if self._stage is _Stage.ACK or not self._items:
                self._last_heard_s = now_s
                self._finish(None, now_s)
            elif self._stage is _Stage.COUNT:
                _log.debug("ignoring an ACCEPTED ACK before the first request: stale, from an earlier transfer")
                self.stats.ignored += 1
            elif self._early_ack_s is None:
                self.stats.ignored += 1
                self._early_ack_s = now_s  # a protocol error unless the vehicle goes on requesting (see above)
            return
        if result == _CANCELLED:
            self._finish(MissionCancelled(by_vehicle=True, mission_type=self._mission_type), now_s)
        else:
            self._finish(MissionRejected(result, self._mission_type), now_s)

    def _finish(self, error: MissionError | None, now_s: float) -> None:
        self._stage = _Stage.DONE
        self.stats.finished_s = now_s
        self._outcome = TransferOutcome(error=error)

    def _count_message(self) -> Any:
        peer = self._peer
        return dialect.MAVLink_mission_count_message(
            peer.target_system, peer.target_component, len(self._items), self._mission_type
        )

    def _item_message(self, seq: int) -> Any:
        return item_to_message(self._items[seq], self._peer.target_system, self._peer.target_component)

    def _send(self, msg: Any, now_s: float) -> Any:
        self._last_sent_s = now_s
        self.stats.messages_sent += 1
        return msg
