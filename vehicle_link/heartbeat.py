"""Heartbeat: our own 1 Hz HEARTBEAT and the vehicle's, as a sans-I/O state machine.

We send HEARTBEAT (type GCS, autopilot INVALID) every ``period_s``; the link counts as lost when no HEARTBEAT
from the vehicle arrived for ``lost_after_s`` (3 s, as MAVSDK). Reference: https://mavlink.io/en/services/heartbeat.html
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vehicle_link.mavlink import dialect

__all__ = ["Heartbeat", "HeartbeatTimings", "VehicleHeartbeat"]

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4


@dataclass(frozen=True, kw_only=True)
class HeartbeatTimings:
    period_s: float = 1.0
    lost_after_s: float = 3.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"period_s must be > 0, got {self.period_s}")
        if not (math.isfinite(self.lost_after_s) and self.lost_after_s > self.period_s):
            raise ValueError(f"lost_after_s must be > period_s, got {self.lost_after_s}")


@dataclass(frozen=True, kw_only=True)
class VehicleHeartbeat:
    """The fields of the vehicle's last HEARTBEAT."""

    system_id: int
    component_id: int
    vehicle_type: int
    autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    received_s: float

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & 128)


def is_autopilot_heartbeat(msg: Any) -> bool:
    """True for the HEARTBEAT of a flight controller (not a GCS, not a component without autopilot)."""
    return bool(msg.get_type() == "HEARTBEAT" and msg.autopilot != MAV_AUTOPILOT_INVALID and msg.type != MAV_TYPE_GCS)


class Heartbeat:
    """Send ours at a fixed rate; track the vehicle's (``target_system``; component 0 = any)."""

    def __init__(self, *, target_system: int = 0, target_component: int = 0, timings: HeartbeatTimings | None = None):
        self.target_system = target_system
        self.target_component = target_component
        self._timings = timings or HeartbeatTimings()
        self._next_send_s = math.inf
        self.last: VehicleHeartbeat | None = None
        self.sent = 0

    def start(self, now_s: float) -> list[Any]:
        self._next_send_s = now_s
        return self.on_tick(now_s)

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if not is_autopilot_heartbeat(msg):
            return []
        system, component = msg.get_srcSystem(), msg.get_srcComponent()
        if self.target_system not in (0, system) or self.target_component not in (0, component):
            return []
        self.last = VehicleHeartbeat(
            system_id=system,
            component_id=component,
            vehicle_type=int(msg.type),
            autopilot=int(msg.autopilot),
            base_mode=int(msg.base_mode),
            custom_mode=int(msg.custom_mode),
            system_status=int(msg.system_status),
            received_s=now_s,
        )
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        if now_s < self._next_send_s:
            return []
        # catch up without a burst after a stall: the next one is one period from now
        self._next_send_s = max(self._next_send_s + self._timings.period_s, now_s)
        self.sent += 1
        return [dialect.MAVLink_heartbeat_message(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE, 3)]

    def silence_s(self, now_s: float) -> float:
        """Seconds since the vehicle's last HEARTBEAT (infinite before the first)."""
        return math.inf if self.last is None else now_s - self.last.received_s

    def connected(self, now_s: float) -> bool:
        """True while the vehicle's HEARTBEAT is younger than ``lost_after_s``."""
        return self.silence_s(now_s) < self._timings.lost_after_s

    @property
    def outcome(self) -> None:
        """A heartbeat never ends; see :meth:`connected`."""
        return None
