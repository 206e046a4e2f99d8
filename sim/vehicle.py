"""Pure kinematic quadrotor: ``step(state, command, dt_s, params) -> state``.

The model is a velocity-commanded point mass whose every step enforces the scenario's limits (paper eqs. 35-36):

- speed ``|v| <= max_speed_mps``;
- acceleration ``|dv| <= max_accel_mps2 * dt``;
- the horizontal course turns at most ``max_yaw_rate`` per second while moving (so the track's curvature is
  bounded by ``yaw_rate / speed``), and the heading follows the course (or a commanded heading, for an orbit's
  yaw behaviours) with yaw rate ``<= max_yaw_rate``;
- outside take-off and landing (``Command.vertical_ok``), the climb or dive angle of the velocity
  ``atan(|v_d| / |v_ne|) <= max_pitch_deg``, exactly, at every magnitude (a vertical velocity request yields no
  vertical motion unless there is horizontal motion to carry it);
- the ground (NED down = 0 at the spawn floor) stops descent; touching it while landing sets ``landed``. A
  descent faster than a touchdown sink rate (``TOUCHDOWN_SINK`` of ``max_accel * dt``) brakes along the velocity
  early enough to reach that rate above the floor, whatever the command (an offboard velocity into the ground
  included): the ground never has to stop the vehicle harder than the acceleration limit would.

Order of the clamps: the request is clipped to the speed and pitch limits, the change of velocity to the
acceleration limit, the course change to the yaw-rate limit, then the pitch limit is re-imposed exactly. If a
command leaves a vertical phase while the vehicle still moves vertically, the pitch limit wins over the
acceleration limit for that step (the autopilot ends vertical phases only once the vertical speed is below
``max_accel * dt``, so this does not happen in flight). Frames:
NED metres about the spawn point, yaw clockwise from north in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from sim.scenario import SimLimits

__all__ = ["Command", "VehicleParams", "VehicleState", "initial_state", "step"]

Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

_COURSE_MIN_SPEED_MPS = 1e-3  # below this the horizontal course is undefined and may start anywhere
_HEADING_MIN_SPEED_MPS = 0.3  # below this the heading holds (or turns to a commanded yaw)
TOUCHDOWN_SINK = 0.8  # of max_accel * dt: the fastest sink rate the ground may stop in one step


@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """Kinematic limits of the model, SI units."""

    max_speed_mps: float
    max_accel_mps2: float
    max_yaw_rate_rad_s: float
    max_pitch_rad: float
    battery_drain_per_s: float = 1.0 / 1800.0
    # (north_min, north_max, east_min, east_max) NED metres where guidance may circle (the fence, less the
    # clearance); ``None``: anywhere. Not used by ``step`` itself.
    circle_area_ne_m: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("max_speed_mps", "max_accel_mps2", "max_yaw_rate_rad_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        if not 0.0 < self.max_pitch_rad <= math.pi / 2:
            raise ValueError(f"max_pitch_rad: must be in (0, pi/2], got {self.max_pitch_rad!r}")
        if not (math.isfinite(self.battery_drain_per_s) and self.battery_drain_per_s >= 0.0):
            raise ValueError(f"battery_drain_per_s: must be >= 0, got {self.battery_drain_per_s!r}")
        area = self.circle_area_ne_m
        if area is not None and not (area[0] <= area[1] and area[2] <= area[3]):
            raise ValueError(f"circle_area_ne_m: must be (n_min <= n_max, e_min <= e_max), got {area!r}")

    @classmethod
    def from_limits(cls, limits: SimLimits) -> VehicleParams:
        return cls(
            max_speed_mps=limits.max_speed_mps,
            max_accel_mps2=limits.max_accel_mps2,
            max_yaw_rate_rad_s=math.radians(limits.max_yaw_rate_dps),
            max_pitch_rad=math.radians(limits.max_pitch_deg),
        )

    @property
    def pitch_slope(self) -> float:
        """``tan(max_pitch)``: the largest ``|v_d| / |v_ne|`` (``inf`` for a 90 degree limit)."""
        return math.inf if self.max_pitch_rad >= math.pi / 2 else math.tan(self.max_pitch_rad)


@dataclass(frozen=True, kw_only=True)
class VehicleState:
    """Kinematic and system state of the vehicle (NED about the spawn point)."""

    t_s: float = 0.0
    pos_ned_m: Vec3 = (0.0, 0.0, 0.0)
    vel_ned_mps: Vec3 = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    armed: bool = False
    landed: bool = True
    battery_frac: float = 1.0

    def __post_init__(self) -> None:
        values = (*self.pos_ned_m, *self.vel_ned_mps, self.yaw_rad, self.yaw_rate_rad_s, self.t_s)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"VehicleState: non-finite field in {self!r}")
        if not 0.0 <= self.battery_frac <= 1.0:
            raise ValueError(f"battery_frac: must be in [0, 1], got {self.battery_frac!r}")


@dataclass(frozen=True, kw_only=True)
class Command:
    """What the autopilot asks of the airframe for one step.

    ``vel_ned_mps`` is the desired velocity (non-finite components count as 0); ``vertical_ok`` marks take-off
    and landing, where the pitch limit does not apply; ``yaw_rad`` is a heading to turn to while hovering, or
    always with ``heading_free`` (the heading then leaves the course: an orbit facing its centre; ``yaw_rad``
    ``None`` holds the heading).
    """

    vel_ned_mps: Vec3 = (0.0, 0.0, 0.0)
    vertical_ok: bool = False
    yaw_rad: float | None = None
    armed: bool = False
    heading_free: bool = False


def initial_state() -> VehicleState:
    """Landed and disarmed at the spawn point, facing north."""
    return VehicleState()


def _clip_norm(v: FloatArray, limit: float) -> FloatArray:
    norm = float(np.linalg.norm(v))
    return v * (limit / norm) if norm > limit else v


def _clip_pitch(v: FloatArray, slope: float) -> FloatArray:
    if math.isinf(slope):
        return v
    bound = slope * math.hypot(v[0], v[1])
    return np.array([v[0], v[1], min(max(v[2], -bound), bound)])


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _limit_course(v_old: FloatArray, v_new: FloatArray, max_turn_rad: float) -> FloatArray:
    """Rotate the horizontal part of ``v_new`` back towards ``v_old``'s course if it turns too far."""
    h_old, h_new = math.hypot(v_old[0], v_old[1]), math.hypot(v_new[0], v_new[1])
    if h_old < _COURSE_MIN_SPEED_MPS or h_new < _COURSE_MIN_SPEED_MPS:
        return v_new
    course_old = math.atan2(v_old[1], v_old[0])
    turn = _wrap(math.atan2(v_new[1], v_new[0]) - course_old)
    if abs(turn) <= max_turn_rad:
        return v_new
    course = course_old + math.copysign(max_turn_rad, turn)
    return np.array([h_new * math.cos(course), h_new * math.sin(course), v_new[2]])


def _sanitise(vel: Vec3) -> FloatArray:
    """Non-finite components count as 0; huge ones are clipped (they are clipped to the speed limit anyway)."""
    return np.array([min(max(v, -1e6), 1e6) if math.isfinite(v) else 0.0 for v in vel], dtype=np.float64)


def _next_velocity(v: FloatArray, command: Command, dt_s: float, params: VehicleParams) -> FloatArray:
    slope = math.inf if command.vertical_ok else params.pitch_slope
    max_dv = params.max_accel_mps2 * dt_s
    wanted = _clip_pitch(_clip_norm(_sanitise(command.vel_ned_mps), params.max_speed_mps), slope)
    v1 = v + _clip_norm(wanted - v, max_dv)
    v1 = _limit_course(v, v1, params.max_yaw_rate_rad_s * dt_s)
    v1 = _clip_norm(_clip_pitch(v1, slope), params.max_speed_mps)
    # Re-impose the acceleration limit; the pitch clip after it moves the vector by a second-order amount only.
    v1 = _clip_norm(_clip_pitch(v + _clip_norm(v1 - v, max_dv), slope), params.max_speed_mps)
    speed = float(np.linalg.norm(v))
    within_pitch = abs(v[2]) <= slope * math.hypot(v[0], v[1]) * (1.0 + 1e-12)
    if float(np.linalg.norm(v1 - v)) > max_dv * (1.0 + 1e-9) and within_pitch:
        # Rare (reversing through near-zero speed while climbing): brake along the current velocity instead,
        # which keeps its course and climb angle and meets every limit exactly.
        v1 = v * max(0.0, 1.0 - max_dv / speed) if speed > 0.0 else np.zeros(3)
    return v1


def _ground_brake(v: FloatArray, v1: FloatArray, height_m: float, dt_s: float, params: VehicleParams) -> FloatArray:
    """``v1``, unless sinking at ``v1`` leaves too little height to brake along it to the touchdown sink rate
    (its stopping distance ``sink * speed / 2a`` plus a step each way): then ``v1`` sinking at the touchdown rate
    if that is within the acceleration limit of ``v``, else braking along ``v``.

    Braking along ``v`` keeps its course and climb angle and changes the velocity by exactly ``max_accel * dt``;
    ``v`` itself passed this test one step earlier, so the braking ends above the floor (by induction)."""
    accel = params.max_accel_mps2
    max_dv = accel * dt_s
    touchdown = TOUCHDOWN_SINK * max_dv
    sink = float(v1[2])
    if sink <= touchdown:
        return v1
    if sink * float(np.linalg.norm(v1)) / (2.0 * accel) + sink * dt_s < height_m - sink * dt_s:
        return v1
    slow = np.array([v1[0], v1[1], touchdown])
    if float(np.linalg.norm(slow - v)) <= max_dv:
        return slow
    speed = float(np.linalg.norm(v))
    return v * max(0.0, 1.0 - max_dv / speed) if speed > 0.0 else np.zeros(3)


def _ground_contact(v: FloatArray, v1: FloatArray, max_dv: float) -> FloatArray:
    """Touching the floor without landing: the sink stops and the horizontal change shares what is left of the
    step's acceleration budget (the sink before contact is below ``max_dv``: see ``_ground_brake``)."""
    dh = v1[:2] - v[:2]
    room = math.sqrt(max(max_dv * max_dv - float(v[2]) ** 2, 0.0))
    norm = math.hypot(dh[0], dh[1])
    if norm > room:
        dh = dh * (room / norm)
    return np.array([v[0] + dh[0], v[1] + dh[1], 0.0])


def _next_yaw(yaw_rad: float, vel: FloatArray, command: Command, dt_s: float, params: VehicleParams) -> float:
    if command.heading_free:
        yaw = command.yaw_rad
        wanted: float | None = yaw if yaw is not None and math.isfinite(yaw) else None
    elif math.hypot(vel[0], vel[1]) >= _HEADING_MIN_SPEED_MPS:
        wanted = math.atan2(vel[1], vel[0])
    elif command.yaw_rad is not None and math.isfinite(command.yaw_rad):
        wanted = command.yaw_rad
    else:
        wanted = None
    if wanted is None:
        return yaw_rad
    max_turn = params.max_yaw_rate_rad_s * dt_s
    return _wrap(yaw_rad + min(max(_wrap(wanted - yaw_rad), -max_turn), max_turn))


def step(state: VehicleState, command: Command, dt_s: float, params: VehicleParams) -> VehicleState:
    """Advance the vehicle by ``dt_s`` seconds under ``command``, never exceeding a limit of ``params``."""
    if not (math.isfinite(dt_s) and 0.0 < dt_s <= 1.0):
        raise ValueError(f"dt_s: must be in (0, 1] s, got {dt_s!r}")
    battery = max(state.battery_frac - (params.battery_drain_per_s * dt_s if command.armed else 0.0), 0.0)
    t_s = state.t_s + dt_s
    v = np.asarray(state.vel_ned_mps, dtype=np.float64)
    wants_down = _sanitise(command.vel_ned_mps)[2] >= 0.0
    if not command.armed or (state.landed and wants_down):
        # On the ground (or disarmed): motionless. Disarming in the air is refused by the autopilot.
        return replace(
            state, t_s=t_s, vel_ned_mps=(0.0, 0.0, 0.0), yaw_rate_rad_s=0.0, armed=command.armed, battery_frac=battery
        )
    v1 = _ground_brake(v, _next_velocity(v, command, dt_s, params), -state.pos_ned_m[2], dt_s, params)
    pos = np.asarray(state.pos_ned_m, dtype=np.float64) + v1 * dt_s
    landed = False
    if pos[2] >= 0.0 and v1[2] >= 0.0:
        pos[2] = 0.0
        max_dv = params.max_accel_mps2 * dt_s
        v1 = _ground_contact(v, v1, max_dv)
        # Landing sets down once the ground can stop what is left of the motion within the acceleration limit.
        landed = command.vertical_ok and float(np.linalg.norm(v)) <= max_dv
        v1 = np.zeros(3) if landed else v1
    yaw = _next_yaw(state.yaw_rad, v1, command, dt_s, params)
    return VehicleState(
        t_s=t_s,
        pos_ned_m=(float(pos[0]), float(pos[1]), float(pos[2])),
        vel_ned_mps=(float(v1[0]), float(v1[1]), float(v1[2])),
        yaw_rad=yaw,
        yaw_rate_rad_s=_wrap(yaw - state.yaw_rad) / dt_s,
        armed=True,
        landed=landed,
        battery_frac=battery,
    )
