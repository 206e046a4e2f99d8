"""Mission execution: which item is current, what the vehicle should do for it, when it is reached.

Behaviour (PX4 navigator semantics, simplified to what the simulator flies):

- NAV_TAKEOFF: vertical climb at the current position to the item's altitude.
- A NAV_WAYPOINT while landed: an implicit vertical take-off to that waypoint's altitude first (as PX4 does).
- NAV_WAYPOINT / NAV_LOITER_TIME: fly-through along the leg from the previous position; the item is reached
  within its acceptance radius (param2, or ``NAV_ACC_RAD`` when 0) or when the vehicle has passed the plane
  through it normal to the leg close to it; a hold time (param1 > 0) stops and waits there.
- DO_CHANGE_SPEED: sets the mission speed (param2 > 0), reached at once.
- NAV_LAND: fly level to the land point (if it has one), then a vertical descent; reached on touchdown.
- NAV_RTL: hands over to RTL mode.

Every item reached produces a MISSION_ITEM_REACHED; after the last the mission state is "complete" (5).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim import mission_items as mi
from sim.flight import land_velocity
from sim.guidance import goto_velocity, leg_velocity
from sim.vehicle import VehicleParams

__all__ = ["ACTIVE", "COMPLETE", "NOT_STARTED", "NO_MISSION", "MissionExecutor", "MissionStep"]

FloatArray = npt.NDArray[np.float64]

# MISSION_STATE
NO_MISSION = 1
NOT_STARTED = 2
ACTIVE = 3
COMPLETE = 5

_VERTICAL_TOLERANCE_M = 0.15


@dataclass(frozen=True, kw_only=True)
class MissionStep:
    """One update's result: the desired velocity, whether it is a vertical phase, and what happened."""

    vel_ned_mps: FloatArray
    phase: str  # "takeoff", "cruise", "landing", "hold"
    reached: tuple[int, ...] = ()
    rtl: bool = False
    again: bool = False  # an item was just passed: compute the next item's guidance in the same tick


@dataclass(kw_only=True)
class _Target:
    seq: int
    command: int
    ned_m: FloatArray | None  # None: at the current position (take-off / land without coordinates)
    accept_m: float
    hold_s: float
    speed_mps: float


class MissionExecutor:
    """Walks through the stored items; ``update`` is called every tick while the mode is MISSION."""

    def __init__(
        self,
        targets: Sequence[tuple[mi.MissionItem, FloatArray | None]],
        default_accept_m: float,
        *,
        min_speed_mps: float = 0.0,
    ) -> None:
        self.min_speed_mps = min_speed_mps
        self._targets = [
            _Target(
                seq=item.seq,
                command=item.command,
                ned_m=ned,
                accept_m=item.param2 if item.param2 > 0 and item.is_position else default_accept_m,
                hold_s=item.param1
                if item.command in (mi.NAV_WAYPOINT, mi.NAV_LOITER_TIME) and item.param1 > 0
                else 0.0,
                speed_mps=item.param2 if item.command == mi.DO_CHANGE_SPEED else math.nan,
            )
            for item, ned in targets
        ]
        self.current = 0
        self.state = NOT_STARTED if self._targets else NO_MISSION
        self.speed_override_mps: float | None = None
        self._leg_start: FloatArray | None = None
        self._hold_until_s: float | None = None
        self._climb_to: FloatArray | None = None
        self._last_pos: FloatArray = np.zeros(3)
        self._settled = True  # vertical speed small enough to end a vertical phase within the accel limit
        self._direct = False  # current waypoint out of reach along the pitch limit: approach by goto (helix)

    @property
    def total(self) -> int:
        return len(self._targets)

    def last_waypoint_ned(self) -> FloatArray | None:
        """Where the mission ends if its last position item is a waypoint (Hold there when complete)."""
        for target in reversed(self._targets):
            if target.command in (mi.NAV_WAYPOINT, mi.NAV_LOITER_TIME) and target.ned_m is not None:
                return target.ned_m
            if target.command != mi.DO_CHANGE_SPEED:
                return None
        return None

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < self.total:
            return False
        self.current = seq
        self.state = NOT_STARTED if self.state == COMPLETE else self.state
        self._leg_start, self._hold_until_s, self._climb_to = None, None, None
        self._direct = False
        return True

    def restart_if_complete(self) -> None:
        if self.state == COMPLETE:
            self.set_current(0)

    def _route(self, pos: FloatArray) -> tuple[list[FloatArray], bool]:
        """Leg start, current waypoint and the following fly-through waypoints; whether to stop at the end."""
        start = self._leg_start if self._leg_start is not None else pos
        route = [start]
        for target in self._targets[self.current :]:
            if target.command == mi.DO_CHANGE_SPEED:
                continue
            if target.command != mi.NAV_WAYPOINT or target.ned_m is None:
                return route, True
            route.append(target.ned_m)
            if target.hold_s > 0.0:
                return route, True
        return route, True

    def _advance(self, pos: FloatArray, *, keep_leg: bool = False) -> None:
        if not keep_leg:
            self._leg_start = pos.copy()
        self._hold_until_s, self._climb_to = None, None
        self._direct = False
        self.current += 1
        if self.current >= self.total:
            self.current = self.total - 1
            self.state = COMPLETE

    def update(
        self, pos: FloatArray, vel: FloatArray, landed: bool, now_s: float, cruise_mps: float, params: VehicleParams
    ) -> MissionStep:
        """Guidance for the current item; advances past reached items (several per call for DO items)."""
        reached: list[int] = []
        self._last_pos = pos
        self._settled = abs(float(vel[2])) <= params.max_accel_mps2 * 0.01
        if self.state in (COMPLETE, NO_MISSION):
            return MissionStep(vel_ned_mps=np.zeros(3), phase="hold")
        self.state = ACTIVE
        step = MissionStep(vel_ned_mps=np.zeros(3), phase="hold", again=True)
        for _ in range(16):  # bounded: a tick passes at most this many items
            if self.state != ACTIVE or not step.again:
                break
            target = self._targets[self.current]
            if target.command == mi.DO_CHANGE_SPEED:
                if math.isfinite(target.speed_mps) and target.speed_mps > 0.0:
                    self.speed_override_mps = target.speed_mps
                self._advance(pos, keep_leg=True)
                step = MissionStep(vel_ned_mps=step.vel_ned_mps, phase=step.phase, reached=(target.seq,), again=True)
            else:
                speed = self.speed_override_mps or cruise_mps
                step = self._fly(target, pos, landed, now_s, speed, params)
            reached.extend(step.reached)
        return MissionStep(vel_ned_mps=step.vel_ned_mps, phase=step.phase, reached=tuple(reached), rtl=step.rtl)

    def _fly(
        self, target: _Target, pos: FloatArray, landed: bool, now_s: float, speed: float, params: VehicleParams
    ) -> MissionStep:
        if target.command == mi.NAV_RTL:
            self._advance(pos)
            return MissionStep(vel_ned_mps=np.zeros(3), phase="hold", reached=(target.seq,), rtl=True)
        if target.command == mi.NAV_TAKEOFF:
            return self._vertical(target, pos, target.ned_m[2] if target.ned_m is not None else pos[2] - 2.5, params)
        if target.command == mi.NAV_LAND:
            return self._land(target, pos, landed, speed, params)
        if target.ned_m is None:
            self._advance(pos)
            return MissionStep(vel_ned_mps=np.zeros(3), phase="hold", reached=(target.seq,), again=True)
        if landed or self._climb_to is not None:
            # implicit take-off: climb vertically to the waypoint's altitude before flying to it
            self._climb_to = (
                self._climb_to if self._climb_to is not None else np.array([pos[0], pos[1], target.ned_m[2]])
            )
            if abs(pos[2] - self._climb_to[2]) > _VERTICAL_TOLERANCE_M or not self._settled:
                return MissionStep(vel_ned_mps=self._climb_velocity(pos, self._climb_to[2], params), phase="takeoff")
            self._climb_to = None
            self._leg_start = pos.copy()
        return self._waypoint(target, pos, now_s, speed, params)

    def _climb_velocity(self, pos: FloatArray, down_m: float, params: VehicleParams) -> FloatArray:
        above = np.array([pos[0], pos[1], down_m])
        return goto_velocity(pos, above, min(1.5, params.max_speed_mps), params, vertical_ok=True)

    def _vertical(self, target: _Target, pos: FloatArray, down_m: float, params: VehicleParams) -> MissionStep:
        if abs(pos[2] - down_m) > _VERTICAL_TOLERANCE_M or not self._settled:
            return MissionStep(vel_ned_mps=self._climb_velocity(pos, down_m, params), phase="takeoff")
        self._advance(pos)
        return MissionStep(vel_ned_mps=np.zeros(3), phase="cruise", reached=(target.seq,), again=True)

    def _land(self, target: _Target, pos: FloatArray, landed: bool, speed: float, params: VehicleParams) -> MissionStep:
        if landed:
            self._advance(pos)
            return MissionStep(vel_ned_mps=np.zeros(3), phase="hold", reached=(target.seq,))
        if target.ned_m is not None:
            above = np.array([target.ned_m[0], target.ned_m[1], pos[2]])
            if float(np.hypot(*(above[:2] - pos[:2]))) > target.accept_m:
                return MissionStep(vel_ned_mps=goto_velocity(pos, above, speed, params), phase="cruise")
        vel = land_velocity(pos, pos[:2], min(0.7, params.max_speed_mps), params)
        return MissionStep(vel_ned_mps=vel, phase="landing")

    def _waypoint(
        self, target: _Target, pos: FloatArray, now_s: float, speed: float, params: VehicleParams
    ) -> MissionStep:
        assert target.ned_m is not None
        if self._hold_until_s is not None:
            if now_s >= self._hold_until_s:
                self._advance(pos)
                return MissionStep(vel_ned_mps=np.zeros(3), phase="cruise", reached=(target.seq,), again=True)
            return MissionStep(vel_ned_mps=goto_velocity(pos, target.ned_m, speed, params), phase="hold")
        route, stop = self._route(pos)
        offset = target.ned_m - pos
        distance = float(np.linalg.norm(offset))
        leg = target.ned_m - route[0]
        passed = float(np.dot(-offset, leg)) >= 0.0 and float(np.linalg.norm(leg)) > 1e-6
        if distance <= target.accept_m or (passed and distance <= 2.0 * target.accept_m + 0.5):
            if target.hold_s > 0.0:
                self._hold_until_s = now_s + target.hold_s
                return MissionStep(vel_ned_mps=goto_velocity(pos, target.ned_m, speed, params), phase="hold")
            self._advance(target.ned_m)
            return MissionStep(vel_ned_mps=np.zeros(3), phase="cruise", reached=(target.seq,), again=True)
        climb = math.atan2(abs(offset[2]), math.hypot(offset[0], offset[1]))
        if climb > params.max_pitch_rad + math.radians(2.0) and abs(offset[2]) > max(target.accept_m, 0.3):
            self._direct = True  # e.g. the first waypoint high above a hovering vehicle
        if self._direct:
            return MissionStep(vel_ned_mps=goto_velocity(pos, target.ned_m, speed, params), phase="cruise")
        vel = leg_velocity(
            pos, route, speed, target.accept_m, params, stop_at_end=stop, min_speed_mps=self.min_speed_mps
        )
        return MissionStep(vel_ned_mps=vel, phase="cruise")
