"""Guidance laws: turn a target (point, mission leg, climb) into a desired velocity for ``sim.vehicle.step``.

All pure functions on NED numpy vectors. The vehicle model enforces the limits whatever guidance asks; guidance
only asks for things the model can deliver so the flown track stays close to the intended one:

- ``goto_velocity``: straight to a point, braking with ``sqrt(2 a d)`` and a proportional tail, so a point is
  reached without overshoot. Gain ``<= yaw_rate / 2`` so the turn radius ``v / yaw_rate`` shrinks faster than the
  distance and the vehicle cannot orbit its target.
- A target steeper than the pitch limit (for example straight above, in offboard, RTL or reposition) is reached
  by a **helical climb**: the vehicle circles the target's vertical axis at radius ``>= 1.3 v / yaw_rate`` while
  climbing or descending at 95 % of the pitch limit, then approaches along a slope within the limit. Pitch,
  speed and yaw rate are never exceeded; the price is a helix of a few metres' radius, which the operator must
  leave room for (documented in ``sim/README.md``).
- ``leg_velocity``: carrot chasing along the mission leg with a speed schedule that brakes for upcoming corners
  (corner speed ``yaw_rate * r_accept / tan(turn / 2)`` and ``yaw_rate * leg / turn``) and for the final stop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from sim.vehicle import VehicleParams

__all__ = ["corner_speed_mps", "goto_velocity", "leg_velocity"]

FloatArray = npt.NDArray[np.float64]

BRAKE_FRACTION = 0.6  # of max_accel used to plan braking, leaving margin for turning
STEEP_MARGIN_RAD = math.radians(3.0)


def _gain(params: VehicleParams) -> float:
    return min(1.0, 0.5 * params.max_yaw_rate_rad_s)


def _approach_speed(
    distance_m: float, speed_mps: float, end_speed_mps: float, params: VehicleParams, gain: float | None = None
) -> float:
    brake = BRAKE_FRACTION * params.max_accel_mps2
    tail = end_speed_mps + (_gain(params) if gain is None else gain) * distance_m
    return min(speed_mps, math.sqrt(end_speed_mps**2 + 2.0 * brake * distance_m), tail)


def _circle(target_ne: FloatArray, speed_mps: float, params: VehicleParams) -> tuple[FloatArray, float, float]:
    """Centre, radius and speed of the climbing circle: about the target, moved (and shrunk, slowed) so that it
    stays inside ``params.circle_area_ne_m``."""
    rate = params.max_yaw_rate_rad_s
    radius_m = max(1.0, 1.3 * speed_mps / rate)
    area = params.circle_area_ne_m
    if area is None:
        return target_ne, radius_m, speed_mps
    # entering the circle overshoots it by up to one turn radius (speed / yaw rate): keep that inside too
    room = max(min(area[1] - area[0], area[3] - area[2]) / 2.0, 0.3)
    if radius_m + speed_mps / rate > room:
        speed_mps = min(speed_mps, room * rate / 2.3)
        radius_m = 1.3 * speed_mps / rate
    edge = radius_m + speed_mps / rate
    low = np.array([area[0], area[2]]) + edge
    high = np.array([area[1], area[3]]) - edge
    center = np.clip(target_ne, np.minimum(low, high), np.maximum(low, high))
    return center, radius_m, speed_mps


def _helix_velocity(pos: FloatArray, target: FloatArray, speed_mps: float, params: VehicleParams) -> FloatArray:
    """Circle (near) the target's vertical axis while climbing/descending within the pitch limit."""
    center, radius_m, speed_mps = _circle(target[:2], speed_mps, params)
    offset = pos[:2] - center
    distance = float(np.hypot(offset[0], offset[1]))
    radial = offset / distance if distance > 1e-6 else np.array([1.0, 0.0])
    tangential = np.array([-radial[1], radial[0]])
    pull = min(max((radius_m - distance) / radius_m, -1.0), 1.0)
    direction = tangential * math.sqrt(1.0 - pull * pull) + radial * pull
    slope = 0.95 * params.pitch_slope
    horizontal = speed_mps / math.sqrt(1.0 + slope * slope)
    dz = float(target[2] - pos[2])
    vertical = math.copysign(min(slope * horizontal, _approach_speed(abs(dz), speed_mps, 0.0, params)), dz)
    return np.array([direction[0] * horizontal, direction[1] * horizontal, vertical])


def goto_velocity(
    pos_ned_m: FloatArray,
    target_ned_m: FloatArray,
    speed_mps: float,
    params: VehicleParams,
    *,
    vertical_ok: bool = False,
) -> FloatArray:
    """Desired velocity to reach ``target_ned_m`` and stop there, at up to ``speed_mps``."""
    error = np.asarray(target_ned_m, dtype=np.float64) - pos_ned_m
    distance = float(np.linalg.norm(error))
    if distance < 1e-6:
        return np.zeros(3)
    horizontal = math.hypot(error[0], error[1])
    steep = math.atan2(abs(error[2]), horizontal) > params.max_pitch_rad - STEEP_MARGIN_RAD
    if not vertical_ok and steep and params.max_pitch_rad < math.pi / 2 and abs(error[2]) > 0.05:
        return _helix_velocity(np.asarray(pos_ned_m), np.asarray(target_ned_m), speed_mps, params)
    # vertical phases cannot orbit their target, so they may close in faster
    gain = 2.0 if vertical_ok else None
    return error / distance * _approach_speed(distance, speed_mps, 0.0, params, gain)


def corner_speed_mps(
    before: FloatArray, corner: FloatArray, after: FloatArray, accept_radius_m: float, params: VehicleParams
) -> float:
    """Largest speed at ``corner`` that the course-rate limit lets the vehicle turn onto the next leg with."""
    leg_in, leg_out = corner - before, after - corner
    len_in, len_out = float(np.linalg.norm(leg_in)), float(np.linalg.norm(leg_out))
    if len_in < 1e-6 or len_out < 1e-6:
        return math.inf
    cos_turn = float(np.dot(leg_in, leg_out)) / (len_in * len_out)
    turn = math.acos(min(max(cos_turn, -1.0), 1.0))
    if turn < 1e-6:
        return math.inf
    rate = params.max_yaw_rate_rad_s
    return min(rate * max(accept_radius_m, 0.2) / math.tan(min(turn, 3.0) / 2.0), rate * min(len_in, len_out) / turn)


def _carrot(pos: FloatArray, start: FloatArray, waypoint: FloatArray, lookahead_m: float) -> FloatArray:
    """The point ``lookahead_m`` ahead of the vehicle's projection on the leg, not beyond the waypoint."""
    leg = waypoint - start
    leg_len = float(np.linalg.norm(leg))
    if leg_len < 1e-6:
        return waypoint
    unit = leg / leg_len
    along = min(max(float(np.dot(pos - start, unit)), 0.0), leg_len)
    return start + unit * min(along + lookahead_m, leg_len)


def _scheduled_speed(
    pos: FloatArray,
    points: list[FloatArray],
    speed_mps: float,
    accept_m: float,
    params: VehicleParams,
    stop: bool,
    floor_mps: float,
) -> float:
    """Cruise speed, braking for the next corners (never below ``floor_mps``) and, if ``stop``, to rest at the end."""
    corners, final = speed_mps, speed_mps
    distance = float(np.linalg.norm(points[1] - pos))
    for index in range(1, min(len(points), 12)):
        if index + 1 < len(points):
            corner = corner_speed_mps(points[index - 1], points[index], points[index + 1], accept_m, params)
            corners = min(corners, _approach_speed(distance, speed_mps, min(corner, speed_mps), params))
            distance += float(np.linalg.norm(points[index + 1] - points[index]))
        elif stop:
            final = _approach_speed(distance, speed_mps, 0.0, params)
    return min(max(corners, min(floor_mps, speed_mps)), final)


def leg_velocity(
    pos_ned_m: FloatArray,
    route_ned_m: Sequence[FloatArray],
    speed_mps: float,
    accept_radius_m: float,
    params: VehicleParams,
    *,
    stop_at_end: bool = True,
    min_speed_mps: float = 0.0,
) -> FloatArray:
    """Desired velocity along ``route_ned_m`` = [leg start, current waypoint, following waypoints...].

    The vehicle chases a carrot on the current leg (lookahead ``max(accept_radius, 1 m)``) and plans its speed
    so it can brake to every upcoming corner's speed (but not below ``min_speed_mps`` while cruising) and, if
    ``stop_at_end``, to rest at the route's end.
    """
    points = [np.asarray(p, dtype=np.float64) for p in route_ned_m]
    heading = _carrot(pos_ned_m, points[0], points[1], max(accept_radius_m, 1.0)) - pos_ned_m
    if float(np.linalg.norm(heading)) < 1e-6:
        heading = points[1] - pos_ned_m
    norm = float(np.linalg.norm(heading))
    if norm < 1e-6:
        return np.zeros(3)
    speed = _scheduled_speed(pos_ned_m, points, speed_mps, accept_radius_m, params, stop_at_end, min_speed_mps)
    return heading / norm * speed
