"""Offboard setpoint streaming (SET_POSITION_TARGET_LOCAL_NED), as a sans-I/O state machine.

One generic streamer: it holds the latest setpoint, sends it at a fixed rate (20-50 Hz; PX4 needs > 2 Hz and
fails safe after ``COM_OF_LOSS_T`` = 1 s without one), sends at once when the setpoint changes, refuses to start
without a setpoint, and has a watchdog that notices its own stalls (a gap longer than ``stall_factor`` periods
between two sends, e.g. a blocked event loop). Frame: MAV_FRAME_LOCAL_NED (1), NED metres about the vehicle's
origin; :func:`enu_to_ned` and :func:`plan_enu_to_vehicle_ned` are the only frame changes.
Reference: https://mavlink.io/en/messages/common.html#SET_POSITION_TARGET_LOCAL_NED and PX4's offboard mode docs.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

from vehicle_link.errors import OffboardError
from vehicle_link.mavlink import dialect, is_from
from vehicle_link.transfer import Peer

__all__ = [
    "OffboardStreamer",
    "PositionTargetNed",
    "PositionVelocityTargetNed",
    "VelocityTargetNed",
    "enu_to_ned",
    "plan_enu_to_vehicle_ned",
]

_log = logging.getLogger(__name__)

MAV_FRAME_LOCAL_NED = 1
TYPE_MASK_POSITION_YAW = 2552  # ignore velocity, acceleration, yaw rate (as MAVSDK)
TYPE_MASK_VELOCITY_YAW = 2503  # ignore position, acceleration, yaw rate (as MAVSDK)
TYPE_MASK_POSITION_VELOCITY_YAW = 2496  # ignore acceleration and yaw rate (MAVSDK set_position_velocity_ned)


def enu_to_ned(east_m: float, north_m: float, up_m: float) -> tuple[float, float, float]:
    """ENU -> NED (same origin): (north, east, down)."""
    return (north_m, east_m, -up_m)


def plan_enu_to_vehicle_ned(
    point_enu_m: tuple[float, float, float], origin_enu_m: tuple[float, float, float]
) -> tuple[float, float, float]:
    """A plan's ENU point -> the vehicle's LOCAL_NED, whose origin is ``origin_enu_m`` in the plan's frame
    (for the simulator: (start.x, start.y, bounds.min.z))."""
    return enu_to_ned(*(p - o for p, o in zip(point_enu_m, origin_enu_m, strict=True)))


def _finite(name: str, *values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: every component must be finite, got {values}")


@dataclass(frozen=True, kw_only=True)
class PositionTargetNed:
    north_m: float
    east_m: float
    down_m: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        _finite("PositionTargetNed", self.north_m, self.east_m, self.down_m, self.yaw_rad)


@dataclass(frozen=True, kw_only=True)
class VelocityTargetNed:
    north_mps: float
    east_mps: float
    down_mps: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        _finite("VelocityTargetNed", self.north_mps, self.east_mps, self.down_mps, self.yaw_rad)


@dataclass(frozen=True, kw_only=True)
class PositionVelocityTargetNed:
    """A position with a velocity feed-forward (PX4: ``v = v_ff + MPC_XY_P (p_sp - p)``) and a yaw."""

    north_m: float
    east_m: float
    down_m: float
    north_mps: float
    east_mps: float
    down_mps: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        _finite(
            "PositionVelocityTargetNed",
            self.north_m,
            self.east_m,
            self.down_m,
            self.north_mps,
            self.east_mps,
            self.down_mps,
            self.yaw_rad,
        )


Setpoint = PositionTargetNed | VelocityTargetNed | PositionVelocityTargetNed


class OffboardStreamer:
    """Stream the latest setpoint to ``peer`` at ``rate_hz``."""

    def __init__(
        self,
        *,
        peer: Peer,
        rate_hz: float = 20.0,
        stall_factor: float = 3.0,
        send_on_change: bool = True,
        catch_up_periods: float = 0.0,
    ) -> None:
        """``send_on_change``: a changed setpoint goes out at once (else only on the rate grid, for a control loop
        that computes a new setpoint every period and wants exactly ``rate_hz``). ``catch_up_periods``: a tick
        that comes less than that many periods late keeps the grid (the next due time is already past: the next
        tick sends again, so a late wake-up does not lower the rate); later than that the grid restarts (no
        burst after a stall). 0: the grid restarts after any tick more than a period late."""
        if not (math.isfinite(rate_hz) and 20.0 <= rate_hz <= 50.0):
            raise ValueError(f"rate_hz must be in [20, 50], got {rate_hz}")
        if not stall_factor > 1.0:
            raise ValueError(f"stall_factor must be > 1, got {stall_factor}")
        self._peer = peer
        self._send_on_change = send_on_change
        if not (math.isfinite(catch_up_periods) and catch_up_periods >= 0.0):
            raise ValueError(f"catch_up_periods must be >= 0, got {catch_up_periods}")
        self._catch_up_s = catch_up_periods / rate_hz
        self.period_s = 1.0 / rate_hz
        self._stall_after_s = stall_factor * self.period_s
        self._setpoint: Setpoint | None = None
        self._streaming = False
        self._start_s = 0.0
        self._last_sent_s: float | None = None
        self._next_due_s = math.inf
        self.sent = 0
        self.stalls = 0
        self.longest_gap_s = 0.0
        self.last_echo: Any = None

    @property
    def streaming(self) -> bool:
        return self._streaming

    @property
    def setpoint(self) -> Setpoint | None:
        return self._setpoint

    @property
    def outcome(self) -> None:
        """A stream has no end of its own; :meth:`stop` ends it."""
        return None

    def start(self, now_s: float) -> list[Any]:
        """Begin streaming; raises :class:`OffboardError` without a setpoint (PX4 would refuse OFFBOARD anyway)."""
        if self._setpoint is None:
            raise OffboardError("refusing to start offboard streaming without a setpoint")
        self._streaming = True
        self._start_s = now_s
        self._next_due_s = now_s + self.period_s
        return [self._send(now_s)]

    def stop(self) -> None:
        self._streaming = False
        self._last_sent_s = None
        self._next_due_s = math.inf

    def set_setpoint(self, setpoint: Setpoint, now_s: float) -> list[Any]:
        """Replace the setpoint; while streaming a changed one goes out at once."""
        changed = setpoint != self._setpoint
        self._setpoint = setpoint
        if self._streaming and changed and self._send_on_change:
            return [self._send(now_s)]
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        # a fixed grid of due times (not "a period after the last send"), so a coarse tick cannot lower the rate
        if not self._streaming or now_s < self._next_due_s - 1e-9:
            return []
        due = self._next_due_s + self.period_s
        if due <= now_s and now_s - self._next_due_s >= self._catch_up_s:
            due = now_s + self.period_s  # after a stall: no burst to catch up
        self._next_due_s = due
        return [self._send(now_s)]

    @property
    def next_due_s(self) -> float:
        """When the next setpoint is due (``inf`` when not streaming; in the past while catching up)."""
        return self._next_due_s

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Keep the vehicle's POSITION_TARGET_LOCAL_NED echo (what it is actually tracking)."""
        if msg.get_type() == "POSITION_TARGET_LOCAL_NED" and is_from(msg, self._peer.target_system, 0):
            self.last_echo = msg
        return []

    @property
    def stalled(self) -> bool:
        """True when some gap between two sends exceeded ``stall_factor`` periods."""
        return self.stalls > 0

    def _send(self, now_s: float) -> Any:
        if self._last_sent_s is not None:
            gap = now_s - self._last_sent_s
            self.longest_gap_s = max(self.longest_gap_s, gap)
            if gap > self._stall_after_s:
                self.stalls += 1
                _log.warning("offboard stream stalled: %.3f s between setpoints (period %.3f s)", gap, self.period_s)
        self._last_sent_s = now_s
        self.sent += 1
        assert self._setpoint is not None  # start() refuses to stream without one
        return _message(self._setpoint, self._peer, int((now_s - self._start_s) * 1000) & 0xFFFFFFFF)


def _message(setpoint: Setpoint, peer: Peer, time_boot_ms: int) -> Any:
    if isinstance(setpoint, PositionTargetNed):
        mask, position, velocity = (
            TYPE_MASK_POSITION_YAW,
            (setpoint.north_m, setpoint.east_m, setpoint.down_m),
            (0.0,) * 3,
        )
    elif isinstance(setpoint, PositionVelocityTargetNed):
        mask = TYPE_MASK_POSITION_VELOCITY_YAW
        position = (setpoint.north_m, setpoint.east_m, setpoint.down_m)
        velocity = (setpoint.north_mps, setpoint.east_mps, setpoint.down_mps)
    else:
        mask, position = TYPE_MASK_VELOCITY_YAW, (0.0,) * 3
        velocity = (setpoint.north_mps, setpoint.east_mps, setpoint.down_mps)
    return dialect.MAVLink_set_position_target_local_ned_message(
        time_boot_ms,
        peer.target_system,
        peer.target_component,
        MAV_FRAME_LOCAL_NED,
        mask,
        *position,
        *velocity,
        0.0,
        0.0,
        0.0,
        setpoint.yaw_rad,
        0.0,
    )
