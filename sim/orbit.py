"""MAV_CMD_DO_ORBIT as PX4 flies it (``FlightTaskOrbit``), kept within the simulator's vehicle limits.

The command (MAVLink ``common.xml``; PX4 ``src/modules/flight_mode_manager/tasks/Orbit``):

- param1 radius (m): > 0 clockwise seen from above, < 0 counter-clockwise; NaN: the current radius when already
  orbiting, else 1 m (PX4's minimum radius). Clipped to [1 m, ``MC_ORBIT_RAD_MAX``].
- param2 tangential speed (m/s, > 0); NaN: the current speed when orbiting, else 1 m/s (PX4's start value).
- param3 yaw behaviour (ORBIT_YAW_BEHAVIOUR): 0 front to the centre, 1 hold the heading the command found,
  2 uncontrolled, 3 front tangent to the circle, 4 RC controlled (no RC here: the heading holds, as 2); NaN:
  ``MC_ORBIT_YAW_MOD``.
- param4 orbits: ignored (PX4 orbits until another mode is chosen).
- param5/6 centre latitude/longitude; NaN (INT32_MAX, or any out-of-range value, in a COMMAND_INT): the current
  centre when orbiting, else the vehicle's position. param7 centre altitude AMSL; NaN: the current altitude. Like
  PX4, param7 is AMSL whatever the frame of a COMMAND_INT (measured: MAVSDK 4.1 sends it so, in frame 3, and a
  NaN centre as INT32_MIN).

Speed on the circle: a circle of radius ``r`` flown at ``v`` needs the course rate ``v / r`` and the centripetal
acceleration ``v^2 / r``, so the speed is capped at ``min(0.9 max_yaw_rate r, sqrt(0.8 max_accel r),
0.95 max_speed)``; the margins leave room for the radial correction and for climbing.

Flight: the vehicle first flies straight to the circle point closest to it at its current altitude and stops
there (PX4 approaches the circle perpendicularly), then circles with PX4's law
``velocity = v * tangent + (r - d) * radial`` (``d`` the distance to the centre), its tangential speed ramped
up at half the acceleration limit, and the altitude error corrected within 90 % of the pitch limit.
Frames: NED metres about the spawn point, headings clockwise from north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim.guidance import goto_velocity
from sim.vehicle import VehicleParams

__all__ = [
    "FRONT_TANGENT",
    "FRONT_TO_CENTER",
    "HOLD_INITIAL_HEADING",
    "UNCONTROLLED",
    "Orbit",
    "OrbitFlight",
    "OrbitRequest",
    "OrbitStep",
    "make_orbit",
    "max_orbit_speed_mps",
]

FloatArray = npt.NDArray[np.float64]

FRONT_TO_CENTER, HOLD_INITIAL_HEADING, UNCONTROLLED, FRONT_TANGENT, RC_CONTROLLED = 0, 1, 2, 3, 4
MIN_RADIUS_M = 1.0
DEFAULT_SPEED_MPS = 1.0
YAW_RATE_FRACTION = 0.9
CENTRIPETAL_FRACTION = 0.8
SPEED_FRACTION = 0.95
ARRIVED_M = 0.3  # the approach ends this close to the circle


def max_orbit_speed_mps(radius_m: float, params: VehicleParams) -> float:
    """Highest tangential speed on a circle of ``radius_m`` that stays within the course-rate, acceleration and
    speed limits, with the margins of the module docstring."""
    return min(
        YAW_RATE_FRACTION * params.max_yaw_rate_rad_s * radius_m,
        math.sqrt(CENTRIPETAL_FRACTION * params.max_accel_mps2 * radius_m),
        SPEED_FRACTION * params.max_speed_mps,
    )


@dataclass(frozen=True, kw_only=True)
class OrbitRequest:
    """A DO_ORBIT command's parameters; ``nan`` / ``None`` mean "unset" (see the module docstring)."""

    radius_m: float  # signed: > 0 clockwise
    speed_mps: float
    yaw_behaviour: float
    center_ne_m: tuple[float, float] | None
    down_m: float | None


@dataclass(frozen=True, kw_only=True)
class Orbit:
    """An orbit as flown: centre (NED north, east), radius, direction, speed, altitude (NED down), yaw."""

    center_ne_m: tuple[float, float]
    radius_m: float
    clockwise: bool
    speed_mps: float
    down_m: float
    yaw_behaviour: int
    initial_yaw_rad: float
    requested_speed_mps: float

    @property
    def signed_radius_m(self) -> float:
        """ORBIT_EXECUTION_STATUS.radius: positive clockwise."""
        return self.radius_m if self.clockwise else -self.radius_m


def make_orbit(
    request: OrbitRequest,
    *,
    current: Orbit | None,
    pos_ned_m: FloatArray,
    yaw_rad: float,
    default_yaw_behaviour: int,
    max_radius_m: float,
    params: VehicleParams,
) -> Orbit:
    """The orbit a command asks for, unset fields filled from ``current`` or the defaults, radius clipped and
    speed capped to what the vehicle can fly (``requested_speed_mps`` keeps the asked speed).

    Raises ``ValueError`` naming the parameter for a zero radius, a speed <= 0 or an unknown yaw behaviour.
    """
    radius = request.radius_m
    if math.isfinite(radius) and radius == 0.0:
        raise ValueError("param1 (radius) must not be 0")
    if math.isfinite(radius):
        clockwise, size = radius > 0.0, abs(radius)
    elif current is not None:
        clockwise, size = current.clockwise, current.radius_m
    else:
        clockwise, size = True, MIN_RADIUS_M
    size = min(max(size, MIN_RADIUS_M), max(max_radius_m, MIN_RADIUS_M))
    speed = request.speed_mps
    if math.isfinite(speed) and speed <= 0.0:
        raise ValueError(f"param2 (velocity) must be > 0, got {speed:g}")
    if not math.isfinite(speed):
        speed = current.requested_speed_mps if current is not None else DEFAULT_SPEED_MPS
    yaw_mode = request.yaw_behaviour
    if not math.isfinite(yaw_mode):
        yaw_mode = current.yaw_behaviour if current is not None else default_yaw_behaviour
    if round(yaw_mode) not in (FRONT_TO_CENTER, HOLD_INITIAL_HEADING, UNCONTROLLED, FRONT_TANGENT, RC_CONTROLLED):
        raise ValueError(f"param3 (yaw behaviour) must be 0-4, got {yaw_mode:g}")
    if request.center_ne_m is not None:
        center = request.center_ne_m
    else:
        center = current.center_ne_m if current is not None else (float(pos_ned_m[0]), float(pos_ned_m[1]))
    down = request.down_m if request.down_m is not None else float(pos_ned_m[2])
    return Orbit(
        center_ne_m=(float(center[0]), float(center[1])),
        radius_m=size,
        clockwise=clockwise,
        speed_mps=min(speed, max_orbit_speed_mps(size, params)),
        down_m=down,
        yaw_behaviour=round(yaw_mode),
        initial_yaw_rad=yaw_rad,
        requested_speed_mps=speed,
    )


@dataclass(frozen=True, kw_only=True)
class OrbitStep:
    """One update: the desired velocity, and the heading command (``heading_free``: not tied to the course;
    ``yaw_rad`` ``None`` then holds the heading)."""

    vel_ned_mps: FloatArray
    yaw_rad: float | None
    heading_free: bool


class OrbitFlight:
    """Flies one ``Orbit``: the approach to the circle, then circling; ``update`` is called every tick."""

    def __init__(self, orbit: Orbit, pos_ned_m: FloatArray, yaw_rad: float) -> None:
        self.orbit = orbit
        offset = np.asarray(pos_ned_m[:2], dtype=np.float64) - np.asarray(orbit.center_ne_m)
        distance = float(np.hypot(*offset))
        radial = offset / distance if distance > 1e-6 else np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
        entry = np.asarray(orbit.center_ne_m) + orbit.radius_m * radial
        self.entry_ned_m = np.array([entry[0], entry[1], float(pos_ned_m[2])])
        self.circling = abs(distance - orbit.radius_m) <= ARRIVED_M

    def radius_error_m(self, pos_ned_m: FloatArray) -> float:
        """Distance to the centre less the radius (horizontal)."""
        offset = np.asarray(pos_ned_m[:2]) - np.asarray(self.orbit.center_ne_m)
        return float(np.hypot(*offset)) - self.orbit.radius_m

    def update(
        self, pos_ned_m: FloatArray, vel_ned_mps: FloatArray, cruise_mps: float, params: VehicleParams, dt_s: float
    ) -> OrbitStep:
        if not self.circling:
            if float(np.hypot(*(self.entry_ned_m[:2] - pos_ned_m[:2]))) > ARRIVED_M:
                return OrbitStep(
                    vel_ned_mps=goto_velocity(pos_ned_m, self.entry_ned_m, cruise_mps, params),
                    yaw_rad=None,
                    heading_free=False,
                )
            self.circling = True
        return self._circle(pos_ned_m, vel_ned_mps, params, dt_s)

    def _circle(self, pos: FloatArray, vel: FloatArray, params: VehicleParams, dt_s: float) -> OrbitStep:
        orbit = self.orbit
        offset = pos[:2] - np.asarray(orbit.center_ne_m)
        distance = float(np.hypot(*offset))
        radial = offset / distance if distance > 1e-6 else np.array([1.0, 0.0])
        tangent = np.array([-radial[1], radial[0]]) if orbit.clockwise else np.array([radial[1], -radial[0]])
        along = max(float(np.dot(vel[:2], tangent)), 0.0)
        speed = min(orbit.speed_mps, along + 0.5 * params.max_accel_mps2 * dt_s)
        correction = min(max(orbit.radius_m - distance, -0.5 * orbit.speed_mps), 0.5 * orbit.speed_mps)
        horizontal = speed * tangent + correction * radial
        h_speed = float(np.hypot(*horizontal))
        climb_room = math.sqrt(max(params.max_speed_mps**2 - h_speed**2, 0.0))
        bound = min(0.9 * params.pitch_slope * h_speed, climb_room)
        down = min(max(orbit.down_m - float(pos[2]), -bound), bound)
        return OrbitStep(
            vel_ned_mps=np.array([horizontal[0], horizontal[1], down]),
            yaw_rad=self._yaw(offset),
            heading_free=orbit.yaw_behaviour != FRONT_TANGENT,
        )

    def _yaw(self, offset: FloatArray) -> float | None:
        mode = self.orbit.yaw_behaviour
        if mode == FRONT_TO_CENTER:
            return math.atan2(-float(offset[1]), -float(offset[0]))
        if mode == HOLD_INITIAL_HEADING:
            return self.orbit.initial_yaw_rad
        return None  # uncontrolled / RC controlled (no RC): hold; tangent: follows the course
