"""One MAVLink command (COMMAND_LONG or COMMAND_INT -> COMMAND_ACK), as a sans-I/O state machine.

Re-sent every ``retry_s`` (COMMAND_LONG with ``confirmation`` incremented, as the spec asks) up to ``attempts``
times; COMMAND_ACK IN_PROGRESS stops the re-sends and waits up to ``in_progress_timeout_s`` for the final ACK.
Reference: https://mavlink.io/en/services/command.html
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from vehicle_link.errors import CommandError, CommandTimeout, LinkError
from vehicle_link.mavlink import dialect, is_from, is_to_us
from vehicle_link.transfer import Peer

__all__ = ["PX4_MODES", "Command", "CommandOutcome", "CommandTimings"]

MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
# PX4 (main mode, sub mode) for MAV_CMD_DO_SET_MODE, see ../shared/VEHICLE.md
PX4_MODES = {
    "MANUAL": (1, 0),
    "POSCTL": (3, 0),
    "TAKEOFF": (4, 2),
    "HOLD": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "OFFBOARD": (6, 0),
}
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5


@dataclass(frozen=True, kw_only=True)
class CommandTimings:
    retry_s: float = 1.0
    attempts: int = 5
    in_progress_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.retry_s) and self.retry_s > 0):
            raise ValueError(f"retry_s must be > 0, got {self.retry_s}")
        if self.attempts < 1:
            raise ValueError(f"attempts must be >= 1, got {self.attempts}")
        if not self.in_progress_timeout_s > 0:
            raise ValueError(f"in_progress_timeout_s must be > 0, got {self.in_progress_timeout_s}")


@dataclass(frozen=True, kw_only=True)
class CommandOutcome:
    error: LinkError | None = None
    result: int = MAV_RESULT_ACCEPTED
    progress_pct: int = 0

    @property
    def ok(self) -> bool:
        return self.error is None


class Command:
    """Send ``command`` (MAV_CMD) with up to seven ``params`` until acknowledged.

    Missing params are 0; NaN means the vehicle's default.

    ``as_int`` sends COMMAND_INT with ``frame`` and params 5/6 as degE7 integers (x/y), param 7 as z."""

    def __init__(
        self,
        command: int,
        params: Sequence[float] = (),
        *,
        peer: Peer,
        timings: CommandTimings | None = None,
        as_int: bool = False,
        frame: int = 0,
    ) -> None:
        if len(params) > 7:
            raise ValueError(f"params: at most 7, got {len(params)}")
        self.command = command
        self._params = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        self._peer = peer
        self._timings = timings or CommandTimings()
        self._as_int = as_int
        self._frame = frame
        self._attempts = 0
        self._last_sent_s = 0.0
        self._in_progress_since_s: float | None = None
        self.progress_pct = 0
        self._outcome: CommandOutcome | None = None

    @property
    def outcome(self) -> CommandOutcome | None:
        return self._outcome

    def start(self, now_s: float) -> list[Any]:
        return [self._send(now_s)]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if self._outcome is not None or msg.get_type() != "COMMAND_ACK" or int(msg.command) != self.command:
            return []
        peer = self._peer
        if not is_from(msg, peer.target_system, peer.target_component):
            return []
        if not is_to_us(msg, peer.own_system, peer.own_component):
            return []
        result = int(msg.result)
        if result == MAV_RESULT_IN_PROGRESS:
            self._in_progress_since_s = now_s
            self.progress_pct = int(getattr(msg, "progress", 0) or 0)
        elif result == MAV_RESULT_ACCEPTED:
            self._outcome = CommandOutcome(result=result, progress_pct=100)
        else:
            self._outcome = CommandOutcome(error=CommandError(self.command, result), result=result)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        if self._outcome is not None:
            return []
        if self._in_progress_since_s is not None:
            if now_s - self._in_progress_since_s >= self._timings.in_progress_timeout_s:
                self._outcome = CommandOutcome(error=CommandTimeout(self.command, self._attempts), result=-1)
            return []
        if now_s - self._last_sent_s < self._timings.retry_s:
            return []
        if self._attempts >= self._timings.attempts:
            self._outcome = CommandOutcome(error=CommandTimeout(self.command, self._attempts), result=-1)
            return []
        return [self._send(now_s)]

    def _send(self, now_s: float) -> Any:
        peer = self._peer
        p = self._params
        self._last_sent_s = now_s
        self._attempts += 1
        if self._as_int:
            x = 0 if math.isnan(p[4]) else round(p[4] * 1e7)
            y = 0 if math.isnan(p[5]) else round(p[5] * 1e7)
            return dialect.MAVLink_command_int_message(
                peer.target_system, peer.target_component, self._frame, self.command, 0, 0, *p[:4], x, y, p[6]
            )
        confirmation = min(self._attempts - 1, 255)
        return dialect.MAVLink_command_long_message(
            peer.target_system, peer.target_component, self.command, confirmation, *p
        )
