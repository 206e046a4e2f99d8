"""Telemetry: a snapshot of the vehicle, message builders, and the per-message stream scheduler.

Default streams and rates follow ``../shared/VEHICLE.md`` (what MAVSDK, MAVProxy and QGroundControl need).
All times are simulation time: ``time_boot_ms`` is the simulated time since start.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from sim.modes import LandedState, Mode

__all__ = [
    "DEFAULT_RATES_HZ",
    "AdsbTrack",
    "OrbitStatus",
    "Snapshot",
    "StreamScheduler",
    "autopilot_version",
    "build",
    "icao_address",
    "message_id",
]

# SYS_STATUS sensor bits: gyro, accel, mag, baro, GPS, rate/attitude/yaw/z/xy control, motors, geofence, AHRS,
# battery, pre-arm check. RC is absent (there is none).
_SENSORS = (
    1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 4096 | 8192 | 16384 | 32768 | (1 << 20) | (1 << 21) | (1 << 25) | (1 << 28)
)
GEOFENCE_BIT = 1 << 20

# MAV_PROTOCOL_CAPABILITY: what this vehicle implements (no FTP, no terrain). Named from the dialect: the bits are
# easy to get wrong (4096 is COMPASS_CALIBRATION, not PARAM_ENCODE_BYTEWISE, which is 16).
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
FLIGHT_SW_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255  # "1.14.0 official", as PX4 encodes it

DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "GPS_RAW_INT": 1.0,
    "ATTITUDE": 10.0,
    "ATTITUDE_QUATERNION": 10.0,
    "LOCAL_POSITION_NED": 5.0,
    "GLOBAL_POSITION_INT": 5.0,
    "VFR_HUD": 4.0,
    "ALTITUDE": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "BATTERY_STATUS": 0.5,
    "HOME_POSITION": 0.5,
    "MISSION_CURRENT": 1.0,
    "POSITION_TARGET_LOCAL_NED": 5.0,
    "ADSB_VEHICLE": 2.0,
    "ORBIT_EXECUTION_STATUS": 2.0,  # while orbiting, as PX4
}


@dataclass(frozen=True, kw_only=True)
class AdsbTrack:
    """A moving obstacle as an ADS-B report: its state ``tslc_s`` (whole seconds) or more before the send time."""

    callsign: str
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_rad: float  # course over ground, clockwise from north
    speed_mps: float
    climb_mps: float  # positive up
    tslc_s: int = 0
    climb_valid: bool = True


@dataclass(frozen=True, kw_only=True)
class OrbitStatus:
    """ORBIT_EXECUTION_STATUS: signed radius (> 0 clockwise), centre latitude/longitude, altitude AMSL."""

    radius_m: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True, kw_only=True)
class Snapshot:
    """Everything the telemetry builders need, captured once per tick."""

    t_s: float
    pos_ned_m: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    yaw_rad: float
    yaw_rate_rad_s: float
    roll_rad: float
    pitch_rad: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    armed: bool
    mode: Mode
    landed_state: LandedState
    battery_frac: float
    fence_ok: bool
    mission_seq: int
    mission_total: int
    mission_state: int
    target: Any | None = None  # the last offboard setpoint message, echoed in offboard
    pitch_slope: float = math.inf  # tan(max_pitch): the level-flight cone of the velocity
    adsb: tuple[AdsbTrack, ...] = field(default=())
    orbit: OrbitStatus | None = None  # set while orbiting
    terminated: bool = False  # flight termination (MAV_STATE_FLIGHT_TERMINATION)

    @property
    def time_boot_ms(self) -> int:
        return int(self.t_s * 1000.0) & 0xFFFFFFFF


def _base_mode(snap: Snapshot) -> int:
    flags = 1 | (128 if snap.armed else 0) | 16 | 8  # custom mode, armed, stabilize, guided
    return flags | (4 if (snap.mode.custom_mode >> 16) & 0xFF == 4 else 0)


def _voltage_mv(snap: Snapshot) -> int:
    return int(4 * (3500 + 700 * snap.battery_frac))


def _heartbeat(snap: Snapshot) -> Any:
    status = mavlink.MAV_STATE_FLIGHT_TERMINATION if snap.terminated else 4 if snap.armed else 3
    return mavlink.MAVLink_heartbeat_message(2, 12, _base_mode(snap), snap.mode.custom_mode, status, 3)


def _sys_status(snap: Snapshot) -> Any:
    health = _SENSORS if snap.fence_ok else _SENSORS & ~GEOFENCE_BIT
    percent = round(100 * snap.battery_frac)
    return mavlink.MAVLink_sys_status_message(
        _SENSORS, _SENSORS, health, 200, _voltage_mv(snap), 500, percent, 0, 0, 0, 0, 0, 0
    )


def _ground(snap: Snapshot) -> tuple[int, int]:
    n, e, _ = snap.vel_ned_mps
    return round(100 * math.hypot(n, e)), round(math.degrees(math.atan2(e, n)) * 100) % 36000


def _gps_raw_int(snap: Snapshot) -> Any:
    vel, cog = _ground(snap)
    return mavlink.MAVLink_gps_raw_int_message(
        int(snap.t_s * 1e6),
        3,
        round(snap.lat_deg * 1e7),
        round(snap.lon_deg * 1e7),
        round(snap.alt_amsl_m * 1000),
        80,
        120,
        vel,
        cog,
        14,
    )


def _attitude(snap: Snapshot) -> Any:
    return mavlink.MAVLink_attitude_message(
        snap.time_boot_ms, snap.roll_rad, snap.pitch_rad, snap.yaw_rad, 0.0, 0.0, snap.yaw_rate_rad_s
    )


def _quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def _attitude_quaternion(snap: Snapshot) -> Any:
    q = _quaternion(snap.roll_rad, snap.pitch_rad, snap.yaw_rad)
    return mavlink.MAVLink_attitude_quaternion_message(snap.time_boot_ms, *q, 0.0, 0.0, snap.yaw_rate_rad_s, [0.0] * 4)


def _local_position(snap: Snapshot) -> Any:
    return mavlink.MAVLink_local_position_ned_message(snap.time_boot_ms, *snap.pos_ned_m, *snap.vel_ned_mps)


def _heading_cdeg(snap: Snapshot) -> int:
    return round(math.degrees(snap.yaw_rad) * 100) % 36000


def _velocity_cm_s(snap: Snapshot) -> tuple[int, int, int]:
    """NED velocity in whole cm/s. In level flight the vertical part is rounded towards zero if rounding alone
    would put the integer vector outside the pitch cone (at a few cm/s, rounding could show up to 90 deg)."""
    n, e, d = (round(v * 100) for v in snap.vel_ned_mps)
    if snap.landed_state == LandedState.IN_AIR and math.isfinite(snap.pitch_slope):
        bound = math.floor(snap.pitch_slope * math.hypot(n, e) + 1e-9)
        d = max(min(d, bound), -bound)
    return n, e, d


def _global_position(snap: Snapshot) -> Any:
    n, e, d = _velocity_cm_s(snap)
    return mavlink.MAVLink_global_position_int_message(
        snap.time_boot_ms,
        round(snap.lat_deg * 1e7),
        round(snap.lon_deg * 1e7),
        round(snap.alt_amsl_m * 1000),
        round(snap.alt_rel_m * 1000),
        n,
        e,
        d,
        _heading_cdeg(snap),
    )


def _vfr_hud(snap: Snapshot) -> Any:
    n, e, d = snap.vel_ned_mps
    speed = math.hypot(n, e)
    throttle = 50 if snap.armed and snap.landed_state != LandedState.ON_GROUND else 0
    return mavlink.MAVLink_vfr_hud_message(speed, speed, _heading_cdeg(snap) // 100, throttle, snap.alt_amsl_m, -d)


def _altitude(snap: Snapshot) -> Any:
    return mavlink.MAVLink_altitude_message(
        int(snap.t_s * 1e6),
        snap.alt_amsl_m,
        snap.alt_amsl_m,
        -snap.pos_ned_m[2],
        snap.alt_rel_m,
        math.nan,
        -snap.pos_ned_m[2],
    )


def _extended_sys_state(snap: Snapshot) -> Any:
    return mavlink.MAVLink_extended_sys_state_message(0, int(snap.landed_state))


def _battery_status(snap: Snapshot) -> Any:
    cells = [_voltage_mv(snap) // 4] * 4 + [65535] * 6
    return mavlink.MAVLink_battery_status_message(
        0, 0, 1, 32767, cells, 500, round(3000 * (1 - snap.battery_frac)), -1, round(100 * snap.battery_frac)
    )


def _home_position(snap: Snapshot) -> Any:
    return mavlink.MAVLink_home_position_message(
        round(snap.home_lat_deg * 1e7),
        round(snap.home_lon_deg * 1e7),
        round(snap.home_alt_amsl_m * 1000),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        int(snap.t_s * 1e6),
    )


def _mission_current(snap: Snapshot) -> Any:
    mode = 1 if snap.mode == Mode.MISSION else 2
    return mavlink.MAVLink_mission_current_message(snap.mission_seq, snap.mission_total, snap.mission_state, mode)


def _position_target(snap: Snapshot) -> Any | None:
    t = snap.target
    if t is None or snap.mode != Mode.OFFBOARD:
        return None
    return mavlink.MAVLink_position_target_local_ned_message(
        snap.time_boot_ms, 1, t.type_mask, t.x, t.y, t.z, t.vx, t.vy, t.vz, t.afx, t.afy, t.afz, t.yaw, t.yaw_rate
    )


ADSB_FLAGS = 1 | 2 | 4 | 8 | 16  # coords, altitude, heading, velocity, callsign valid
ADSB_VERTICAL_VELOCITY_VALID = 128


def icao_address(callsign: str) -> int:
    """The 24-bit ICAO address of a moving obstacle: stable per id (CRC-32 of the callsign)."""
    return zlib.crc32(callsign.encode()) & 0xFFFFFF


def _orbit_execution_status(snap: Snapshot) -> Any | None:
    orbit = snap.orbit
    if orbit is None:
        return None
    return mavlink.MAVLink_orbit_execution_status_message(
        int(snap.t_s * 1e6), orbit.radius_m, 0, round(orbit.lat_deg * 1e7), round(orbit.lon_deg * 1e7), orbit.alt_amsl_m
    )  # frame 0: MAV_FRAME_GLOBAL, altitude AMSL (as PX4)


def adsb_messages(snap: Snapshot) -> list[Any]:
    """One ADSB_VEHICLE per report (emitter UAV, geometric altitude, callsign = id, ``tslc``, flag 128 when the
    vertical speed is valid)."""
    messages = []
    for track in snap.adsb:
        icao = icao_address(track.callsign)
        heading = round(math.degrees(track.heading_rad) * 100) % 36000
        flags = ADSB_FLAGS | (ADSB_VERTICAL_VELOCITY_VALID if track.climb_valid else 0)
        callsign = track.callsign.encode("ascii", "replace")[:8]
        messages.append(
            mavlink.MAVLink_adsb_vehicle_message(
                icao,
                round(track.lat_deg * 1e7),
                round(track.lon_deg * 1e7),
                1,
                round(track.alt_amsl_m * 1000),
                heading,
                min(round(track.speed_mps * 100), 65535),
                min(max(round(track.climb_mps * 100), -32768), 32767),
                callsign,
                14,
                min(max(track.tslc_s, 0), 255),
                flags,
                0,
            )
        )
    return messages


_BUILDERS: dict[str, Callable[[Snapshot], Any]] = {
    "HEARTBEAT": _heartbeat,
    "SYS_STATUS": _sys_status,
    "GPS_RAW_INT": _gps_raw_int,
    "ATTITUDE": _attitude,
    "ATTITUDE_QUATERNION": _attitude_quaternion,
    "LOCAL_POSITION_NED": _local_position,
    "GLOBAL_POSITION_INT": _global_position,
    "VFR_HUD": _vfr_hud,
    "ALTITUDE": _altitude,
    "EXTENDED_SYS_STATE": _extended_sys_state,
    "BATTERY_STATUS": _battery_status,
    "HOME_POSITION": _home_position,
    "MISSION_CURRENT": _mission_current,
    "POSITION_TARGET_LOCAL_NED": _position_target,
    "ORBIT_EXECUTION_STATUS": _orbit_execution_status,
}


def build(name: str, snap: Snapshot) -> list[Any]:
    """The messages of stream ``name`` for ``snap`` (empty if the stream has nothing to say now)."""
    if name == "ADSB_VEHICLE":
        return adsb_messages(snap)
    msg = _BUILDERS[name](snap)
    return [] if msg is None else [msg]


def autopilot_version(uid: int) -> Any:
    return mavlink.MAVLink_autopilot_version_message(
        CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, uid
    )


def message_id(name: str) -> int:
    return int(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"))


_NAME_BY_ID = {message_id(name): name for name in DEFAULT_RATES_HZ}


class StreamScheduler:
    """Which streams are due, in simulation time; rates changeable per message id (SET_MESSAGE_INTERVAL)."""

    def __init__(self, rates_hz: Mapping[str, float] | None = None) -> None:
        """``rates_hz`` overrides default rates (the scenario's ``traffic.rate_hz`` for ADSB_VEHICLE)."""
        self.default_hz = {**DEFAULT_RATES_HZ, **(rates_hz or {})}
        self.interval_s: dict[str, float | None] = {name: 1.0 / hz for name, hz in self.default_hz.items()}
        self._next_s: dict[str, float] = dict.fromkeys(DEFAULT_RATES_HZ, 0.0)

    @staticmethod
    def name_of(msg_id: int) -> str | None:
        return _NAME_BY_ID.get(msg_id)

    def set_interval(self, name: str, interval_us: float, now_s: float) -> None:
        """``interval_us``: -1 stops the stream, 0 restores the default, > 0 sets the interval."""
        if interval_us < 0:
            self.interval_s[name] = None
        elif interval_us == 0:
            self.interval_s[name] = 1.0 / self.default_hz[name]
        else:
            self.interval_s[name] = max(interval_us * 1e-6, 0.001)
        self._next_s[name] = now_s

    def due(self, now_s: float) -> list[str]:
        names = []
        for name, interval in self.interval_s.items():
            if interval is None or now_s + 1e-9 < self._next_s[name]:
                continue
            names.append(name)
            following = self._next_s[name] + interval
            self._next_s[name] = following if following > now_s else now_s + interval
        return names
