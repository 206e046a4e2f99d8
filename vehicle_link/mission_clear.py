"""Mission clear (MISSION_CLEAR_ALL -> MISSION_ACK), as a sans-I/O state machine.

CLEAR_ALL is idempotent, so it is re-sent every ``retry_s`` until an ACK of the same mission type arrives; the
transfer gives up after ``inactivity_timeout_s``. Reference: https://mavlink.io/en/services/mission.html.
"""

from __future__ import annotations

from typing import Any

from vehicle_link.errors import MissionCancelled, MissionError, MissionRejected, MissionTimeout
from vehicle_link.mavlink import dialect, is_from, is_to_us
from vehicle_link.mission_item import MissionType
from vehicle_link.transfer import Peer, TransferOutcome, TransferStats, TransferTimings

__all__ = ["MissionClear"]

_ACCEPTED = 0
_CANCELLED = 15


class MissionClear:
    """Clear the vehicle's plan of ``mission_type``."""

    def __init__(
        self, *, peer: Peer, mission_type: int = MissionType.MISSION, timings: TransferTimings | None = None
    ) -> None:
        self._peer = peer
        self._mission_type = int(mission_type)
        self._timings = timings or TransferTimings()
        self._started = False
        self._started_s = 0.0
        self._last_sent_s = 0.0
        self._outcome: TransferOutcome | None = None
        self.stats = TransferStats(mission_type=self._mission_type)

    @property
    def outcome(self) -> TransferOutcome | None:
        return self._outcome

    def start(self, now_s: float) -> list[Any]:
        if self._started:
            raise RuntimeError("clear already started")
        self._started = True
        self._started_s = now_s
        self.stats.started_s = now_s
        return [self._send(now_s)]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if not self._started or self._outcome is not None or msg.get_type() != "MISSION_ACK":
            return []
        peer = self._peer
        if not (
            is_from(msg, peer.target_system, peer.target_component)
            and is_to_us(msg, peer.own_system, peer.own_component)
        ):
            return []
        if int(getattr(msg, "mission_type", 0)) != self._mission_type:
            return []
        result = int(msg.type)
        error: MissionError | None = None
        if result == _CANCELLED:
            error = MissionCancelled(by_vehicle=True, mission_type=self._mission_type)
        elif result != _ACCEPTED:
            error = MissionRejected(result, self._mission_type)
        self.stats.finished_s = now_s
        self._outcome = TransferOutcome(error=error)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        if not self._started or self._outcome is not None:
            return []
        if now_s - self._started_s >= self._timings.inactivity_timeout_s:
            self.stats.finished_s = now_s
            stage = "waiting for the ACK of MISSION_CLEAR_ALL"
            self._outcome = TransferOutcome(
                error=MissionTimeout(stage, self._timings.inactivity_timeout_s, self._mission_type)
            )
            return []
        if now_s - self._last_sent_s < self._timings.retry_s:
            return []
        self.stats.resends += 1
        return [self._send(now_s)]

    def _send(self, now_s: float) -> Any:
        self._last_sent_s = now_s
        self.stats.messages_sent += 1
        peer = self._peer
        return dialect.MAVLink_mission_clear_all_message(peer.target_system, peer.target_component, self._mission_type)
