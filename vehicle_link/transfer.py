"""What the three mission-transfer state machines share: timings, the peer's address, outcome and counters."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle_link.errors import MissionError
from vehicle_link.mission_item import MissionItem, MissionType

__all__ = ["Peer", "TransferOutcome", "TransferStats", "TransferTimings"]


@dataclass(frozen=True, kw_only=True)
class TransferTimings:
    """Ground-side timing of a mission transfer.

    ``retry_s``: silence after which we re-send what only we can re-send (MISSION_COUNT before the first
    request, the last item before the ACK, REQUEST_LIST / REQUEST_INT on download, CLEAR_ALL).
    ``request_retry_s``: on download, re-request an item not received after this long (the side that drives a
    transfer re-requests; PX4 does it after 250 ms).
    ``inactivity_timeout_s``: give up after this long without any message that belongs to the transfer
    (a deadline on silence, not a retry count, so a slow lossy link still finishes).
    """

    retry_s: float = 0.5
    request_retry_s: float = 0.25
    inactivity_timeout_s: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.retry_s) and self.retry_s > 0):
            raise ValueError(f"retry_s must be > 0, got {self.retry_s}")
        if not (math.isfinite(self.request_retry_s) and self.request_retry_s > 0):
            raise ValueError(f"request_retry_s must be > 0, got {self.request_retry_s}")
        if not (math.isfinite(self.inactivity_timeout_s) and self.inactivity_timeout_s > self.retry_s):
            raise ValueError(
                f"inactivity_timeout_s must be > retry_s ({self.retry_s}), got {self.inactivity_timeout_s}"
            )


@dataclass(frozen=True, kw_only=True)
class Peer:
    """Our own MAVLink ids and the vehicle's (``target_component`` 0 accepts any component of the target)."""

    own_system: int = 246
    own_component: int = 195
    target_system: int = 1
    target_component: int = 1

    def __post_init__(self) -> None:
        for name in ("own_system", "target_system"):
            if not 1 <= getattr(self, name) <= 255:
                raise ValueError(f"{name} must be in [1, 255], got {getattr(self, name)}")
        for name in ("own_component", "target_component"):
            if not 0 <= getattr(self, name) <= 255:
                raise ValueError(f"{name} must be in [0, 255], got {getattr(self, name)}")
        if (self.own_system, self.own_component) == (255, 190):
            raise ValueError("own ids 255/190 are QGroundControl's; MAVSDK ignores them, pick others")


@dataclass(frozen=True, kw_only=True)
class TransferOutcome:
    """The end of a transfer: ``error`` is None on success; ``items`` holds what a download received."""

    error: MissionError | None = None
    items: tuple[MissionItem, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass(kw_only=True)
class TransferStats:
    """Counters of one transfer, for progress displays and benchmarks."""

    mission_type: int = MissionType.MISSION
    total: int = 0
    done: int = 0
    messages_sent: int = 0
    resends: int = 0
    duplicates_received: int = 0
    ignored: int = 0
    started_s: float = 0.0
    finished_s: float | None = None

    @property
    def duration_s(self) -> float | None:
        return None if self.finished_s is None else self.finished_s - self.started_s
