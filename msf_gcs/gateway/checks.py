"""The item-by-item check of a sparse mission as it arrives, against the service's scenario (exact geometry).

Each item a GCS uploads is judged on arrival, so a refusal names the right item (``../shared/design/service.md``
1.6, answer table). Refusals are :class:`vehicle_link.Rejection` values: a MAV_MISSION_RESULT and the STATUSTEXT.

* commands: NAV_WAYPOINT, NAV_LOITER_TIME, NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH and DO_* (176-240, passed
  to the vehicle, which decides) are plannable; DO_JUMP, conditions (112-159), other NAV_* commands (loiter
  unlimited, spline, VTOL ...) are ``UNSUPPORTED`` (3): the planner cannot vouch for what they fly;
* frames: relative altitude (3, 6) and AMSL (0, 5) for position items; terrain, local and unknown frames are
  ``UNSUPPORTED_FRAME`` (2);
* a position outside the map: latitude (north) ``INVALID_PARAM5_X`` (10), longitude (east) ``INVALID_PARAM6_Y``
  (11), altitude ``INVALID_PARAM7`` (12); a waypoint closer than r_safe to an obstacle (exact distance)
  ``INVALID_PARAM5_X``.
"""

from __future__ import annotations

import numpy as np

from msf_gcs.gateway.legs import (
    AMSL_FRAMES,
    GROUND_M,
    LEG_GOALS,
    NAV_LAND,
    NAV_RTL,
    NAV_TAKEOFF,
    RELATIVE_FRAMES,
    item_enu_m,
)
from planners import Scenario
from planners.world import CollisionChecker, build_world
from vehicle_link import MissionItem, Rejection

__all__ = ["ItemChecks", "is_plannable_command"]

UNSUPPORTED_FRAME = 2
UNSUPPORTED = 3
INVALID_PARAM5_X = 10
INVALID_PARAM6_Y = 11
INVALID_PARAM7 = 12
_DO_FIRST, _DO_LAST = 176, 240
_DO_JUMP = 177
_NAV_KEPT = LEG_GOALS | {NAV_TAKEOFF, NAV_LAND, NAV_RTL}


def is_plannable_command(command: int) -> bool:
    """True for the commands a planned mission may hold (see the module docstring)."""
    if command in _NAV_KEPT:
        return True
    return _DO_FIRST <= command <= _DO_LAST and command != _DO_JUMP


class ItemChecks:
    """``check(item, count)`` for :class:`vehicle_link.MissionServer`; builds the scenario's world once."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.checker = CollisionChecker(build_world(scenario))
        # one query here, off the event loop: on a fresh install it compiles the clearance kernel (seconds), which
        # would otherwise stall the mission protocol at the first positioned item past the GCS's timeouts
        self.checker.clearance(np.asarray(scenario.start_enu_m, dtype=float))

    def __call__(self, item: MissionItem, count: int) -> Rejection | None:
        seq = item.seq
        if not is_plannable_command(item.command):
            return Rejection(UNSUPPORTED, f"msf: item {seq}: cmd {item.command} unsupported")
        if item.command == NAV_RTL or item.command not in _NAV_KEPT:
            return None  # RTL and DO_* items carry no position we fly to
        if item.frame not in RELATIVE_FRAMES | AMSL_FRAMES:
            return Rejection(UNSUPPORTED_FRAME, f"msf: item {seq}: frame {item.frame} unsupported")
        if item.command in (NAV_TAKEOFF, NAV_LAND) and item.x_dege7 == 0 and item.y_dege7 == 0:
            return self._altitude(item) if item.command == NAV_TAKEOFF else None  # at the current position
        if item.x_dege7 == 0 and item.y_dege7 == 0:
            return Rejection(INVALID_PARAM5_X, f"msf: wp {seq}: no position")
        point = item_enu_m(item, self.scenario.home)
        assert point is not None  # the frame was checked above
        outside = self._outside(seq, point, check_altitude=item.command != NAV_LAND)
        if outside is not None:
            return outside
        if item.command == NAV_TAKEOFF:
            return None  # the vehicle climbs where it stands: the broker checks that column
        probe = np.array([point[0], point[1], point[2] if item.command != NAV_LAND else max(point[2], 0.0)])
        clearance = self.checker.clearance(probe)
        r_safe = self.checker.r_safe_m
        if clearance < r_safe:
            return Rejection(INVALID_PARAM5_X, f"msf: wp {seq} in obstacle ({clearance:.2f} < {r_safe:g} m)")
        return None

    def _altitude(self, item: MissionItem) -> Rejection | None:
        point = item_enu_m(item, self.scenario.home)
        assert point is not None
        low, high = self.scenario.bounds.min_enu_m[2], self.scenario.bounds.max_enu_m[2]
        if not low + GROUND_M < point[2] <= high:
            return Rejection(INVALID_PARAM7, f"msf: wp {item.seq} outside map (alt {point[2]:.1f} m)")
        return None

    def _outside(self, seq: int, point: tuple[float, float, float], *, check_altitude: bool) -> Rejection | None:
        low, high = self.scenario.bounds.min_enu_m, self.scenario.bounds.max_enu_m
        axes = ((1, "north", INVALID_PARAM5_X), (0, "east", INVALID_PARAM6_Y), (2, "alt", INVALID_PARAM7))
        for axis, name, result in axes:
            if axis == 2 and not check_altitude:
                continue
            value = point[axis]
            if value < low[axis] - 1e-6:
                return Rejection(result, f"msf: wp {seq} outside map ({name} {value:.1f} < {low[axis]:g} m)")
            if value > high[axis] + 1e-6:
                return Rejection(result, f"msf: wp {seq} outside map ({name} {value:.1f} > {high[axis]:g} m)")
        return None
