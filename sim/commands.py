"""Command handling (COMMAND_LONG / COMMAND_INT -> exactly one COMMAND_ACK to the sender) and the other
non-mission messages: SET_MODE, parameters, offboard setpoints, MISSION_SET_CURRENT.

Per ``../shared/VEHICLE.md``: non-finite params mean "use the default"; every handler is idempotent (MAVSDK
retransmits); a refused mode change is TEMPORARILY_REJECTED; unknown commands get UNSUPPORTED; REQUEST_MESSAGE
ACKs first and then sends the message.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from sim import orbit as ob
from sim.messages import NOTICE, WARNING, Outgoing, Peer, is_for_us
from sim.modes import Mode, mode_from_custom
from sim.params import decode_param_value, encode_param_value
from sim.telemetry import DEFAULT_RATES_HZ, StreamScheduler, autopilot_version, build, message_id

if TYPE_CHECKING:
    from sim.autopilot import Autopilot

__all__ = ["MESSAGE_HANDLERS", "handle_command", "item_reached"]

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
UID = 0x4D5346_53494D01  # "MSF" "SIM" 1: non-zero, stable


@dataclass(frozen=True, kw_only=True)
class _Args:
    command: int
    params: tuple[float, float, float, float, float, float, float]  # 5/6 in degrees for COMMAND_INT too
    frame: int


def _args(msg: Any) -> _Args:
    if msg.get_type() == "COMMAND_INT":
        lat = msg.x * 1e-7 if msg.x != 0x7FFFFFFF else math.nan
        lon = msg.y * 1e-7 if msg.y != 0x7FFFFFFF else math.nan
        values = (msg.param1, msg.param2, msg.param3, msg.param4, lat, lon, msg.z)
        return _Args(command=int(msg.command), params=tuple(float(v) for v in values), frame=int(msg.frame))  # type: ignore[arg-type]
    values = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    return _Args(command=int(msg.command), params=tuple(float(v) for v in values), frame=0)  # type: ignore[arg-type]


def item_reached(seq: int) -> Any:
    return mavlink.MAVLink_mission_item_reached_message(seq)


def _ack(peer: Peer, command: int, result: int) -> Outgoing:
    return Outgoing(
        msg=mavlink.MAVLink_command_ack_message(command, result, 0, 0, peer.system, peer.component),
        link_id=peer.link_id,
    )


def _finite(value: float, default: float) -> float:
    return value if math.isfinite(value) else default


def _arm(ap: Autopilot, a: _Args) -> int:
    if a.params[0] >= 0.5:
        return ACCEPTED if ap.arm() else DENIED
    return ACCEPTED if ap.disarm(force=int(a.params[1]) == 21196) else DENIED


def _takeoff(ap: Autopilot, a: _Args) -> int:
    default = ap.params.get("MIS_TAKEOFF_ALT")
    alt_amsl = a.params[6]
    alt_rel = alt_amsl - ap.scenario.home.alt_amsl_m if math.isfinite(alt_amsl) else default
    if math.isfinite(alt_amsl) and alt_rel <= 0.0 < alt_amsl:
        # MAVProxy's ``takeoff N`` puts a relative N in param7 (AMSL for PX4): below the ground as AMSL, it can
        # only mean a height above home.
        alt_rel = alt_amsl
    if ap.mode == Mode.TAKEOFF or ap.state.landed or ap.mode == Mode.HOLD:
        ap.takeoff_to(alt_rel)
        return ACCEPTED
    return TEMPORARILY_REJECTED


def _mode_result(ok: bool) -> int:
    return ACCEPTED if ok else TEMPORARILY_REJECTED


def _set_mode(ap: Autopilot, a: _Args) -> int:
    if not int(_finite(a.params[0], 1)) & 1:
        return DENIED  # only custom modes
    mode = mode_from_custom(int(_finite(a.params[1], 0)), int(_finite(a.params[2], 0)))
    if mode is None:
        return DENIED
    if mode == Mode.TAKEOFF:
        return _takeoff(ap, _Args(command=22, params=(math.nan,) * 7, frame=0))
    return _mode_result(ap.set_mode(mode))


def _mission_start(ap: Autopilot, a: _Args) -> int:
    if ap.mission.total == 0:
        return DENIED
    first = int(_finite(a.params[0], 0))
    if 0 < first < ap.mission.total:
        ap.mission.set_current(first)
    return _mode_result(ap.set_mode(Mode.MISSION))


def _mission_current_msg(ap: Autopilot) -> Any:
    seq, total, state = ap.mission_current()
    return mavlink.MAVLink_mission_current_message(seq, total, state, 1 if ap.mode == Mode.MISSION else 2)


def _set_current(ap: Autopilot, a: _Args) -> int:
    if not ap.mission.set_current(int(_finite(a.params[0], -1))):
        return DENIED
    ap.pending.append(Outgoing(msg=_mission_current_msg(ap)))  # confirmed by MISSION_CURRENT with that seq
    return ACCEPTED


def _change_speed(ap: Autopilot, a: _Args) -> int:
    speed = a.params[1]
    if not math.isfinite(speed) or speed == -1:
        return ACCEPTED
    if speed == -2:
        ap.speed_override_mps = None
        return ACCEPTED
    if speed <= 0:
        return DENIED
    ap.speed_override_mps = min(max(speed, ap.scenario.limits.min_speed_mps, 0.1), ap.scenario.limits.max_speed_mps)
    return ACCEPTED


def _reposition(ap: Autopilot, a: _Args) -> int:
    if ap.state.landed or not ap.state.armed:
        return TEMPORARILY_REJECTED
    pos_enu = ap.pos_enu()
    lat, lon, alt = a.params[4], a.params[5], a.params[6]
    if math.isfinite(lat) and math.isfinite(lon):
        x, y, _ = ap.frames.geodetic_to_enu(lat, lon, ap.scenario.home.alt_amsl_m)
    else:
        x, y = float(pos_enu[0]), float(pos_enu[1])
    if math.isfinite(alt):
        z = alt if a.frame in (3, 6, 10, 11) else alt - ap.scenario.home.alt_amsl_m
    else:
        z = float(pos_enu[2])
    if not ap.world.inside_bounds(np.array([x, y, z])) or not ap.fence.allows((x, y, z)):
        return DENIED  # PX4 refuses a reposition the geofence does not allow
    ap.set_mode(Mode.HOLD, reason="reposition")
    ap.hold_target = np.asarray(ap.frames.enu_to_ned((x, y, z)))
    speed = a.params[0]
    ap.hold_speed_mps = min(speed, ap.scenario.limits.max_speed_mps) if math.isfinite(speed) and speed > 0 else None
    return ACCEPTED


def _orbit_request(ap: Autopilot, a: _Args) -> ob.OrbitRequest:
    """The command's parameters, centre and altitude in NED (the altitude clamped into the bounds).

    A latitude/longitude out of range counts as unset: MAVSDK sends a NaN centre as INT32_MIN in a COMMAND_INT.
    """
    radius, speed, yaw_mode, _, lat, lon, alt = a.params
    center: tuple[float, float] | None = None
    if math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90.0 and abs(lon) <= 180.0:
        x, y, _ = ap.frames.geodetic_to_enu(lat, lon, ap.scenario.home.alt_amsl_m)
        n, e, _ = ap.frames.enu_to_ned((x, y, 0.0))
        center = (n, e)
    down = None
    if math.isfinite(alt):  # AMSL whatever the frame, as PX4 reads it
        down = float(ap.clamp_ned(np.array([0.0, 0.0, ap.alt_to_down(alt - ap.scenario.home.alt_amsl_m)]))[2])
    return ob.OrbitRequest(radius_m=radius, speed_mps=speed, yaw_behaviour=yaw_mode, center_ne_m=center, down_m=down)


def _orbit_inside_bounds(ap: Autopilot, orbit: ob.Orbit) -> bool:
    x, y, _ = ap.frames.ned_to_enu((orbit.center_ne_m[0], orbit.center_ne_m[1], 0.0))
    reach = orbit.radius_m + ap.scenario.limits.r_safe_m
    low, high = ap.scenario.bounds_min_enu_m, ap.scenario.bounds_max_enu_m
    return low[0] <= x - reach and x + reach <= high[0] and low[1] <= y - reach and y + reach <= high[1]


def _orbit(ap: Autopilot, a: _Args) -> int:
    """MAV_CMD_DO_ORBIT (``sim.orbit``): DENIED for bad parameters or a circle leaving the bounds."""
    if ap.state.landed or not ap.state.armed:
        return TEMPORARILY_REJECTED
    request = _orbit_request(ap, a)
    current = ap.orbit.orbit if ap.orbit is not None and ap.mode == Mode.ORBIT else None
    try:
        orbit = ob.make_orbit(
            request,
            current=current,
            pos_ned_m=ap.pos(),
            yaw_rad=ap.state.yaw_rad,
            default_yaw_behaviour=int(ap.params.get("MC_ORBIT_YAW_MOD")),
            max_radius_m=ap.params.get("MC_ORBIT_RAD_MAX"),
            params=ap.vparams,
        )
    except ValueError as error:
        ap.say(WARNING, f"Orbit: {error}")
        return DENIED
    if not _orbit_inside_bounds(ap, orbit):
        ap.say(WARNING, "Orbit: circle outside the bounds")
        return DENIED
    if orbit.speed_mps < orbit.requested_speed_mps - 1e-9:
        ap.say(NOTICE, f"Orbit speed limited to {orbit.speed_mps:.2f} m/s")
        ap.event("limit_clamp", detail=f"orbit speed {orbit.requested_speed_mps:g} -> {orbit.speed_mps:.3f} m/s")
    previous, ap.orbit = ap.orbit, ob.OrbitFlight(orbit, ap.pos(), ap.state.yaw_rad)
    if not ap.set_mode(Mode.ORBIT, reason="DO_ORBIT"):
        ap.orbit = previous
        return TEMPORARILY_REJECTED
    ap.event("orbit", radius_m=orbit.signed_radius_m, speed_mps=round(orbit.speed_mps, 3), yaw=orbit.yaw_behaviour)
    return ACCEPTED


def _message_interval(ap: Autopilot, a: _Args) -> int:
    name = StreamScheduler.name_of(int(_finite(a.params[0], -1)))
    if name is None:
        return DENIED
    ap.streams.set_interval(name, _finite(a.params[1], 0.0), ap.t_s)
    return ACCEPTED


_SIMPLE: dict[int, Callable[[Autopilot, _Args], int]] = {
    400: _arm,
    22: _takeoff,
    21: lambda ap, a: _mode_result(ap.set_mode(Mode.LAND)),
    20: lambda ap, a: _mode_result(ap.set_mode(Mode.RTL)),
    176: _set_mode,
    300: _mission_start,
    224: _set_current,
    178: _change_speed,
    192: _reposition,
    34: _orbit,
    511: _message_interval,
}


def _requested(ap: Autopilot, msg_id: int) -> list[Any] | None:
    """The message(s) REQUEST_MESSAGE asks for, or ``None`` if this vehicle cannot send it."""
    if msg_id == message_id("AUTOPILOT_VERSION"):
        return [autopilot_version(UID)]
    name = StreamScheduler.name_of(msg_id)
    if name is None or name not in DEFAULT_RATES_HZ:
        return None
    return build(name, ap.snapshot())


def handle_command(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    """One COMMAND_ACK addressed back to the sender (plus the message for requests)."""
    a = _args(msg)
    if a.command in _SIMPLE:
        return [_ack(peer, a.command, _SIMPLE[a.command](ap, a))]
    if a.command in (512, 520, 410):
        msg_id = {520: message_id("AUTOPILOT_VERSION"), 410: message_id("HOME_POSITION")}.get(a.command)
        wanted = _requested(ap, msg_id if msg_id is not None else int(_finite(a.params[0], -1)))
        if wanted is None:
            return [_ack(peer, a.command, UNSUPPORTED)]
        return [_ack(peer, a.command, ACCEPTED), *(Outgoing(msg=m, link_id=peer.link_id) for m in wanted)]
    return [_ack(peer, a.command, UNSUPPORTED)]


# -- other messages ---------------------------------------------------------------------------------------------


def _on_set_mode(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if msg.target_system != 1 or not msg.base_mode & 1:
        return []
    custom = int(msg.custom_mode)
    mode = mode_from_custom((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
    if mode == Mode.TAKEOFF:
        _takeoff(ap, _Args(command=22, params=(math.nan,) * 7, frame=0))
    elif mode is not None:
        ap.set_mode(mode, reason="SET_MODE")
    return []


def _param_value(ap: Autopilot, index: int) -> Any:
    spec = ap.params.specs[index]
    value = encode_param_value(ap.params.value_at(index), spec.type)
    return mavlink.MAVLink_param_value_message(spec.name.encode(), value, spec.type, len(ap.params), index)


def _on_param_request_list(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if not is_for_us(msg):
        return []
    return [Outgoing(msg=_param_value(ap, i), link_id=peer.link_id) for i in range(len(ap.params))]


def _param_name(raw: Any) -> str:
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


def _on_param_request_read(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if not is_for_us(msg):
        return []
    index = int(msg.param_index)
    if index < 0:
        found = ap.params.index_of(_param_name(msg.param_id))
        if found is None:
            return []
        index = found
    if not 0 <= index < len(ap.params):
        return []
    return [Outgoing(msg=_param_value(ap, index), link_id=peer.link_id)]


def _on_param_set(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if not is_for_us(msg):
        return []
    name = _param_name(msg.param_id)
    index = ap.params.index_of(name)
    if index is None:
        return []
    spec = ap.params.specs[index]
    raw_type = int(msg.param_type) if int(msg.param_type) in (6, 9) else spec.type
    value = decode_param_value(float(msg.param_value), raw_type)
    if ap.params.set(name, value):
        ap.event("param_set", name=name, value=ap.params.get(name))
    return [Outgoing(msg=_param_value(ap, index))]  # the echo is the ACK; broadcast so every GCS stays in sync


def _on_setpoint(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if msg.target_system == 1 and int(msg.coordinate_frame) in (1, 8):  # LOCAL_NED, BODY_NED
        ap.set_setpoint(msg)
    return []


def _on_mission_set_current(ap: Autopilot, msg: Any, peer: Peer) -> list[Outgoing]:
    if not is_for_us(msg):
        return []
    ap.mission.set_current(int(msg.seq))
    return [Outgoing(msg=_mission_current_msg(ap))]


MESSAGE_HANDLERS: dict[str, Callable[[Autopilot, Any, Peer], list[Outgoing]]] = {
    "SET_MODE": _on_set_mode,
    "PARAM_REQUEST_LIST": _on_param_request_list,
    "PARAM_REQUEST_READ": _on_param_request_read,
    "PARAM_SET": _on_param_set,
    "SET_POSITION_TARGET_LOCAL_NED": _on_setpoint,
    "MISSION_SET_CURRENT": _on_mission_set_current,
}
