"""Per-mode guidance for the modes other than MISSION: Hold (and reposition), Takeoff, Land, RTL, Offboard.

Each returns a desired NED velocity and a phase ("takeoff", "landing", "cruise", "hold") that decides whether the
pitch limit applies (it does not in "takeoff" and "landing", which are vertical) and the reported landed state.

RTL: fly to the point above home at the return altitude ``max(current, RTL_RETURN_ALT)`` (capped below the
bounds' ceiling by the vehicle's clearance), on a straight line when that is within the pitch limit, otherwise by
the helical climb of ``sim.guidance``; then a vertical descent to touchdown.

Offboard (SET_POSITION_TARGET_LOCAL_NED, LOCAL_NED): a position setpoint is flown to at up to ``MPC_XY_VEL_MAX``
(through ``goto_velocity``, so a target straight above is reached by a helix within the pitch limit); a velocity
setpoint is passed to the model, which clips it to the limits (a purely vertical velocity request therefore gives
no vertical motion: climbing needs horizontal motion within ``max_pitch_deg``). Position targets are clamped into
the bounds. A position **and** a velocity (type mask 2496, MAVSDK ``set_position_velocity_ned``) are PX4's
position control with feed-forward: ``v = v_ff + K (p_sp - p)`` with ``K = MPC_XY_P`` horizontally and
``MPC_Z_P`` vertically, the horizontal part capped at ``MPC_XY_VEL_MAX``, then the model's limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim.guidance import goto_velocity
from sim.vehicle import TOUCHDOWN_SINK, VehicleParams

__all__ = [
    "Setpoint",
    "hold_velocity",
    "land_velocity",
    "offboard_velocity",
    "position_feedforward_velocity",
    "rtl_velocity",
    "takeoff_velocity",
]

FloatArray = npt.NDArray[np.float64]
ARRIVED_M = 0.15


@dataclass(frozen=True, kw_only=True)
class Setpoint:
    """A parsed offboard setpoint (NED about the spawn point); ``None`` fields are ignored by the type mask."""

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_mps: tuple[float, float, float] | None
    yaw_rad: float | None
    received_s: float


def takeoff_velocity(pos: FloatArray, target_down_m: float, speed_mps: float, params: VehicleParams) -> FloatArray:
    """Vertical climb (or descent) at the current horizontal position."""
    return goto_velocity(pos, np.array([pos[0], pos[1], target_down_m]), speed_mps, params, vertical_ok=True)


def land_velocity(
    pos: FloatArray, over_ne_m: FloatArray, speed_mps: float, params: VehicleParams, dt_s: float = 0.01
) -> FloatArray:
    """Vertical descent over ``over_ne_m`` at up to ``speed_mps``, slowing near the ground to a touchdown sink
    rate the acceleration limit can stop in one step (so touchdown is not an impact)."""
    vel = goto_velocity(pos, np.array([over_ne_m[0], over_ne_m[1], 0.0]), speed_mps, params, vertical_ok=True)
    return np.array([vel[0], vel[1], max(vel[2], TOUCHDOWN_SINK * params.max_accel_mps2 * dt_s)])


def hold_velocity(pos: FloatArray, target: FloatArray, speed_mps: float, params: VehicleParams) -> FloatArray:
    return goto_velocity(pos, target, speed_mps, params)


def rtl_velocity(
    pos: FloatArray,
    return_down_m: float,
    landing: bool,
    speeds_mps: tuple[float, float],
    params: VehicleParams,
    *,
    home_ne_m: FloatArray | None = None,
) -> tuple[FloatArray, bool]:
    """RTL: return above home (the NED origin, or ``home_ne_m``: a rally point) at the return altitude, then
    land vertically.

    Returns the desired velocity and whether the vertical landing phase has begun (it begins once the vehicle is
    within ``ARRIVED_M`` of home horizontally and stays begun).
    """
    cruise_mps, land_mps = speeds_mps
    home = np.zeros(2) if home_ne_m is None else np.asarray(home_ne_m, dtype=np.float64)
    if landing or math.hypot(pos[0] - home[0], pos[1] - home[1]) <= ARRIVED_M:
        return land_velocity(pos, home, land_mps, params), True  # default dt: the 100 Hz tick
    return goto_velocity(pos, np.array([home[0], home[1], return_down_m]), cruise_mps, params), False


def position_feedforward_velocity(
    pos: FloatArray,
    target_ned_m: FloatArray,
    feedforward_ned_mps: FloatArray,
    speed_mps: float,
    gains: tuple[float, float],
) -> FloatArray:
    """PX4's position controller with velocity feed-forward: ``v_ff + K (p_sp - p)``, horizontal part capped at
    ``speed_mps`` (``MPC_XY_VEL_MAX``); ``gains`` = (``MPC_XY_P``, ``MPC_Z_P``) in 1/s."""
    error = np.asarray(target_ned_m, dtype=np.float64) - pos
    vel = np.asarray(feedforward_ned_mps, dtype=np.float64) + np.array([gains[0], gains[0], gains[1]]) * error
    horizontal = math.hypot(vel[0], vel[1])
    if horizontal > speed_mps:
        vel[:2] *= speed_mps / horizontal
    return vel


def offboard_velocity(
    pos: FloatArray,
    setpoint: Setpoint | None,
    speed_mps: float,
    params: VehicleParams,
    gains: tuple[float, float] = (0.95, 1.0),
) -> FloatArray:
    """Desired velocity in offboard: position (goto), velocity, or position with velocity feed-forward."""
    if setpoint is None:
        return np.zeros(3)
    if setpoint.pos_ned_m is not None and setpoint.vel_ned_mps is not None:
        return position_feedforward_velocity(
            pos, np.asarray(setpoint.pos_ned_m), np.asarray(setpoint.vel_ned_mps), speed_mps, gains
        )
    if setpoint.pos_ned_m is not None:
        return goto_velocity(pos, np.asarray(setpoint.pos_ned_m), speed_mps, params)
    if setpoint.vel_ned_mps is not None:
        return np.asarray(setpoint.vel_ned_mps, dtype=np.float64)
    return np.zeros(3)
