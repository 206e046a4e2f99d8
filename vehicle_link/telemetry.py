"""Telemetry: a snapshot of the vehicle's state, updated only from an allowlist of message types.

Units and frames are in the names: LOCAL_POSITION_NED is NED metres about the vehicle's origin, GLOBAL_POSITION_INT
gives degrees and metres (AMSL and relative to home). PX4 modes are decoded from HEARTBEAT ``custom_mode``
(``main << 16 | sub << 24``, see ``../shared/VEHICLE.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

__all__ = ["TELEMETRY_TYPES", "Telemetry", "TelemetrySnapshot", "px4_mode_name"]

TELEMETRY_TYPES = frozenset(
    {
        "HEARTBEAT",
        "GLOBAL_POSITION_INT",
        "LOCAL_POSITION_NED",
        "ATTITUDE",
        "EXTENDED_SYS_STATE",
        "MISSION_CURRENT",
        "MISSION_ITEM_REACHED",
        "HOME_POSITION",
        "BATTERY_STATUS",
        "SYS_STATUS",
        "STATUSTEXT",
    }
)

_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
_PX4_AUTO = {1: "READY", 2: "TAKEOFF", 3: "HOLD", 4: "MISSION", 5: "RTL", 6: "LAND"}


def px4_mode_name(custom_mode: int) -> str:
    """PX4 flight mode name of a HEARTBEAT ``custom_mode``, e.g. ``HOLD`` for 50593792."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main == 4:
        return _PX4_AUTO.get(sub, f"AUTO({sub})")
    return _PX4_MAIN.get(main, f"UNKNOWN({main})")


@dataclass(frozen=True, kw_only=True)
class TelemetrySnapshot:
    """What we last heard. NaN means "not received yet" only for the float fields documented as such."""

    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_amsl_m: float = math.nan
    alt_rel_m: float = math.nan
    pos_ned_m: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    vel_ned_mps: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    roll_rad: float = math.nan
    pitch_rad: float = math.nan
    yaw_rad: float = math.nan
    mode: str = "UNKNOWN"
    armed: bool = False
    landed_state: int = 0
    mission_seq: int = -1
    mission_total: int = 0
    mission_state: int = 0
    last_reached_seq: int = -1
    home_lat_deg: float = math.nan
    home_lon_deg: float = math.nan
    home_alt_amsl_m: float = math.nan
    battery_remaining_pct: int = -1
    battery_voltage_v: float = math.nan
    statustext: tuple[str, ...] = ()
    updated_s: float = math.nan


@dataclass
class Telemetry:
    """Accumulates :class:`TelemetrySnapshot` from the vehicle's messages (one per type in the allowlist)."""

    max_statustext: int = 20
    _snapshot: TelemetrySnapshot = field(default_factory=TelemetrySnapshot)
    _texts: deque[str] = field(default_factory=deque)

    @property
    def snapshot(self) -> TelemetrySnapshot:
        return self._snapshot

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        kind = msg.get_type()
        if kind not in TELEMETRY_TYPES:
            return []
        changes = getattr(self, "_" + kind.lower())(msg)
        if changes:
            self._snapshot = dataclasses.replace(self._snapshot, updated_s=now_s, **changes)
        return []

    def _heartbeat(self, msg: Any) -> dict[str, Any]:
        if msg.type == 6 or msg.autopilot == 8:  # a GCS or a component without autopilot
            return {}
        mode = px4_mode_name(int(msg.custom_mode)) if msg.base_mode & 1 else "UNKNOWN"
        return {"mode": mode, "armed": bool(msg.base_mode & 128)}

    def _global_position_int(self, msg: Any) -> dict[str, Any]:
        return {
            "lat_deg": msg.lat / 1e7,
            "lon_deg": msg.lon / 1e7,
            "alt_amsl_m": msg.alt / 1000.0,
            "alt_rel_m": msg.relative_alt / 1000.0,
        }

    def _local_position_ned(self, msg: Any) -> dict[str, Any]:
        return {"pos_ned_m": (msg.x, msg.y, msg.z), "vel_ned_mps": (msg.vx, msg.vy, msg.vz)}

    def _attitude(self, msg: Any) -> dict[str, Any]:
        return {"roll_rad": msg.roll, "pitch_rad": msg.pitch, "yaw_rad": msg.yaw}

    def _extended_sys_state(self, msg: Any) -> dict[str, Any]:
        return {"landed_state": int(msg.landed_state)}

    def _mission_current(self, msg: Any) -> dict[str, Any]:
        total = int(getattr(msg, "total", 0) or 0)
        return {
            "mission_seq": int(msg.seq),
            "mission_total": total,
            "mission_state": int(getattr(msg, "mission_state", 0)),
        }

    def _mission_item_reached(self, msg: Any) -> dict[str, Any]:
        return {"last_reached_seq": int(msg.seq)}

    def _home_position(self, msg: Any) -> dict[str, Any]:
        return {
            "home_lat_deg": msg.latitude / 1e7,
            "home_lon_deg": msg.longitude / 1e7,
            "home_alt_amsl_m": msg.altitude / 1000.0,
        }

    def _battery_status(self, msg: Any) -> dict[str, Any]:
        cells = [v for v in msg.voltages if v != 0xFFFF]
        volts = sum(cells) / 1000.0 if cells else math.nan
        return {"battery_remaining_pct": int(msg.battery_remaining), "battery_voltage_v": volts}

    def _sys_status(self, msg: Any) -> dict[str, Any]:
        if msg.voltage_battery in (0xFFFF, 0) or not math.isnan(self._snapshot.battery_voltage_v):
            return {}
        return {"battery_voltage_v": msg.voltage_battery / 1000.0, "battery_remaining_pct": int(msg.battery_remaining)}

    def _statustext(self, msg: Any) -> dict[str, Any]:
        text = msg.text
        if isinstance(text, bytes):
            text = text.decode("utf-8", "replace")
        self._texts.append(str(text).rstrip("\x00"))
        while len(self._texts) > self.max_statustext:
            self._texts.popleft()
        return {"statustext": tuple(self._texts)}
