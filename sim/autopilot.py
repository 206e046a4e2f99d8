"""The simulated PX4 autopilot: a sans-I/O machine around the pure vehicle model.

``on_message(msg, now_s, link_id)`` handles one received MAVLink message and returns replies; ``on_tick(now_s)``
advances the simulation in fixed steps of ``dt_s`` up to ``now_s`` (simulation time) and returns what to
broadcast. The I/O loop owns the clock and the sockets (``sim.runner``).

Each step: mode guidance -> ``vehicle.step`` -> safety (the bounds as a geofence, the uploaded geofence and its
``GF_ACTION``, exact distances to every static and moving obstacle, collisions as STATUSTEXT CRITICAL and log
events) -> mode transitions and timers (take-off done, landing, auto-disarm, offboard loss failsafe).
Fence and rally plans (``sim.fence``, ``sim.rally``) arrive over the mission protocol; RTL goes to the closest
rally point or home; DO_ORBIT flies ``sim.orbit``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from sim import commands, fence_guard, flight, observe, rally, safety
from sim import fence as fn
from sim import mission_items as mi
from sim import orbit as ob
from sim.frames import Frames
from sim.messages import Outgoing, is_for_us, peer_of, statustext
from sim.mission_exec import MissionExecutor
from sim.mission_protocol import FENCE, RALLY, MissionProtocol, PlanChecks
from sim.modes import LandedState, Mode
from sim.params import ParamTable
from sim.scenario import SimScenario
from sim.telemetry import Snapshot, StreamScheduler, build
from sim.vehicle import Command, VehicleParams, VehicleState, step
from sim.world import World

__all__ = ["Autopilot"]

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


class Autopilot:
    """One simulated vehicle: model state, flight mode logic, mission, parameters and telemetry streams."""

    def __init__(self, scenario: SimScenario, *, tick_hz: float = 100.0, log_hz: float = 10.0) -> None:
        if not 10.0 <= tick_hz <= 1000.0:
            raise ValueError(f"tick_hz: must be in [10, 1000], got {tick_hz!r}")
        self.scenario = scenario
        self.world = World(scenario)
        self.frames = Frames(home=scenario.home, spawn_enu_m=scenario.spawn_enu_m)
        self.params = ParamTable(scenario.limits)
        self.vparams = replace(VehicleParams.from_limits(scenario.limits), circle_area_ne_m=self._circle_area())
        self.dt_s = 1.0 / tick_hz
        self._ticks = 0
        self._log_every = max(1, round(tick_hz / log_hz))
        self.state = VehicleState()
        self.mode = Mode.HOLD
        self.phase = "hold"
        self.streams = StreamScheduler({"ADSB_VEHICLE": scenario.traffic.rate_hz})
        rally_checks = PlanChecks(check_item=self._check_rally_point, check_plan=rally.check_plan)
        plans = {FENCE: PlanChecks(check_item=fn.check_item, check_plan=fn.check_plan), RALLY: rally_checks}
        self.protocol = MissionProtocol(
            check_item=self._check_item, check_mission=self._check_mission, plan_checks=plans
        )
        self._plan_versions = dict(self.protocol.versions)
        self.fence = fn.Fence()  # the uploaded fence's active zones
        self.plan_fence_ok = True
        self.rally_enu_m: tuple[tuple[float, float, float], ...] = ()
        self.rtl_home_ne_m = np.zeros(2)  # where RTL lands: home (the NED origin) or a rally point
        self.orbit: ob.OrbitFlight | None = None
        self.heading: tuple[float | None, bool] = (None, False)  # heading command (yaw, free of the course)
        self.terminated = False
        self.mission = MissionExecutor([], self.params.get("NAV_ACC_RAD"))
        self._mission_version = 0
        self.events: list[dict[str, Any]] = []  # flight-log records, drained by the I/O loop
        self.records: list[dict[str, Any]] = []
        self.pending: list[Outgoing] = []  # broadcasts queued by handlers, sent with the next tick
        self.hold_target: FloatArray | None = None
        self.hold_speed_mps: float | None = None
        self.takeoff_down_m = 0.0
        self.rtl_down_m = 0.0
        self.rtl_landing = False
        self.setpoint: flight.Setpoint | None = None
        self.setpoint_msg: Any | None = None
        self.speed_override_mps: float | None = None
        self.armed_at_s = 0.0
        self.flew = False
        self.landed_since_s: float | None = None
        self.fence_ok = True
        self.colliding: set[str] = set()
        self._last_mission_current: tuple[int, int, int] | None = None
        self._last_status: tuple[Mode, bool, LandedState] | None = None
        self._last_clamp_event_s = -math.inf
        self.prev_vel = np.zeros(3)
        self.accel = np.zeros(3)

    def _circle_area(self) -> tuple[float, float, float, float]:
        """The bounds in NED about the spawn point, less the clearance: where a climbing circle may go."""
        margin = self.scenario.limits.r_safe_m
        (x0, y0, _), (x1, y1, _) = self.scenario.bounds_min_enu_m, self.scenario.bounds_max_enu_m
        sx, sy, _ = self.scenario.spawn_enu_m
        north = sorted((y0 - sy + margin, y1 - sy - margin))
        east = sorted((x0 - sx + margin, x1 - sx - margin))
        return (north[0], north[1], east[0], east[1])

    # -- time ---------------------------------------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        return self._ticks * self.dt_s

    def event(self, kind: str, **fields: Any) -> None:
        record = {"t": round(self.t_s, 3), "event": kind, **fields}
        self.events.append(record)
        log.info("event %s", record)

    def say(self, severity: int, text: str) -> None:
        self.pending.append(Outgoing(msg=statustext(severity, text)))

    # -- geometry -----------------------------------------------------------------------------------------------

    def pos(self) -> FloatArray:
        return np.asarray(self.state.pos_ned_m, dtype=np.float64)

    def pos_enu(self) -> FloatArray:
        return np.asarray(self.frames.ned_to_enu(self.state.pos_ned_m))

    def clamp_ned(self, target_ned: FloatArray, margin_m: float = 0.0) -> FloatArray:
        """Clamp a NED target into the bounds (the ceiling lowered by the clearance, sides by ``margin_m``)."""
        enu = np.asarray(self.frames.ned_to_enu((float(target_ned[0]), float(target_ned[1]), float(target_ned[2]))))
        side = np.array([margin_m, margin_m, 0.0])
        low = np.asarray(self.scenario.bounds_min_enu_m) + side
        top = max(min(self.scenario.limits.r_safe_m, 0.5), margin_m)
        high = np.asarray(self.scenario.bounds_max_enu_m) - np.array([margin_m, margin_m, top])
        clamped = np.clip(enu, low, np.maximum(high, low))
        return np.asarray(self.frames.enu_to_ned((float(clamped[0]), float(clamped[1]), float(clamped[2]))))

    def alt_to_down(self, alt_rel_m: float) -> float:
        """NED down of a relative altitude (ENU z)."""
        return self.scenario.spawn_enu_m[2] - alt_rel_m

    # -- mission plumbing ---------------------------------------------------------------------------------------

    def _check_item(self, item: mi.MissionItem) -> tuple[int, str] | None:
        return mi.check_item(item, self.scenario, self.frames)

    def _check_rally_point(self, item: mi.MissionItem) -> tuple[int, str] | None:
        return rally.check_item(item, self.scenario, self.frames)

    def _check_mission(self, items: list[mi.MissionItem]) -> str | None:
        limits = self.scenario.limits
        return mi.check_mission(items, self.frames, limits.max_pitch_deg, limits.max_turn_deg)

    def _reload_mission(self) -> None:
        targets: list[tuple[mi.MissionItem, FloatArray | None]] = []
        for item in self.protocol.items:
            ned: FloatArray | None = None
            if item.is_position:
                enu = mi.item_enu_m(item, self.frames)
                at_current = item.command in (mi.NAV_TAKEOFF, mi.NAV_LAND) and item.x_dege7 == item.y_dege7 == 0
                if not at_current:
                    ned = np.asarray(self.frames.enu_to_ned(enu))
                elif item.command == mi.NAV_TAKEOFF:  # only the altitude matters: take-off is vertical
                    ned = np.array([math.nan, math.nan, self.alt_to_down(enu[2])])
            targets.append((item, ned))
        self.mission = MissionExecutor(
            targets, self.params.get("NAV_ACC_RAD"), min_speed_mps=self.scenario.limits.min_speed_mps
        )
        self._mission_version = self.protocol.version
        if self.mode == Mode.MISSION:
            self.set_mode(Mode.HOLD, reason="mission replaced")

    # -- modes --------------------------------------------------------------------------------------------------

    def offboard_streaming(self) -> bool:
        sp = self.setpoint
        return sp is not None and self.t_s - sp.received_s <= self.params.get("COM_OF_LOSS_T")

    def set_mode(self, mode: Mode, *, reason: str = "command") -> bool:
        """Switch mode if allowed now (PX4's rules, simplified); returns whether the mode is now ``mode``."""
        if mode == self.mode:
            return True
        if mode in (Mode.MANUAL, Mode.POSCTL) or self.terminated:
            return False  # no RC: PX4 refuses manual modes without manual control
        if mode == Mode.ORBIT and self.orbit is None:
            return False  # entered by DO_ORBIT only
        if mode == Mode.MISSION and self.mission.total == 0:
            return False
        if mode == Mode.OFFBOARD and not self.offboard_streaming():
            return False
        if mode == Mode.READY:
            mode = Mode.HOLD
        previous, self.mode = self.mode, mode
        self._enter(mode)
        self.event("mode", previous=previous.name, mode=mode.name, reason=reason)
        return True

    def _enter(self, mode: Mode) -> None:
        pos = self.pos()
        if mode == Mode.HOLD:
            stop = pos + self.prev_vel * np.linalg.norm(self.prev_vel) / (2.0 * 0.6 * self.vparams.max_accel_mps2)
            self.hold_target, self.hold_speed_mps = self.clamp_ned(np.array([stop[0], stop[1], pos[2]])), None
        elif mode == Mode.TAKEOFF:
            self.takeoff_down_m = float(
                self.clamp_ned(np.array([pos[0], pos[1], self.alt_to_down(self.params.get("MIS_TAKEOFF_ALT"))]))[2]
            )
        elif mode == Mode.RTL:
            alt_now = -pos[2] + self.scenario.spawn_enu_m[2]
            wanted = max(alt_now, self.params.get("RTL_RETURN_ALT"))
            self.rtl_down_m = float(self.clamp_ned(np.array([0.0, 0.0, self.alt_to_down(wanted)]))[2])
            self.rtl_landing = False
            self.rtl_home_ne_m, index = rally.return_destination_ne_m(self.pos(), self.frames, self.rally_enu_m)
            if index >= 0:
                self.event("rtl_destination", rally_point=index)
        elif mode == Mode.MISSION:
            self.mission.restart_if_complete()

    def takeoff_to(self, alt_rel_m: float) -> None:
        pos = self.pos()
        self.set_mode(Mode.TAKEOFF)
        self.takeoff_down_m = float(self.clamp_ned(np.array([pos[0], pos[1], self.alt_to_down(alt_rel_m)]))[2])

    def arm(self) -> bool:
        if self.state.armed:
            return True
        if not self.state.landed or self.mode in (Mode.LAND, Mode.RTL) or fence_guard.arming_denied(self):
            return False
        self.state = replace(self.state, armed=True)
        self.armed_at_s, self.flew, self.landed_since_s = self.t_s, False, None
        self.event("armed")
        return True

    def disarm(self, *, force: bool = False) -> bool:
        if not self.state.armed:
            return True
        if not self.state.landed:
            return False  # even forced (``force``): a disarm in the air would drop the vehicle; refused here
        self.state = replace(self.state, armed=False)
        self.event("disarmed")
        return True

    # -- messages -----------------------------------------------------------------------------------------------

    def on_message(self, msg: Any, now_s: float, link_id: int = 0) -> list[Outgoing]:
        """Handle one message received on ``link_id``; returns the replies to send."""
        kind = msg.get_type()
        if kind.startswith("MISSION_") and kind not in ("MISSION_SET_CURRENT",):
            replies = self.protocol.on_message(msg, self.t_s, link_id)
            self._drain_protocol()
            return replies
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return commands.handle_command(self, msg, peer_of(msg, link_id)) if is_for_us(msg) else []
        handler = commands.MESSAGE_HANDLERS.get(kind)
        if handler is None:
            return []
        return handler(self, msg, peer_of(msg, link_id))

    def _drain_protocol(self) -> None:
        for text in self.protocol.events:
            self.event("mission_transfer", detail=text)
        self.protocol.events.clear()
        if self.protocol.version != self._mission_version:
            self._reload_mission()
        versions = self.protocol.versions
        if versions[FENCE] != self._plan_versions[FENCE]:
            fence_guard.reload_fence(self)
        if versions[RALLY] != self._plan_versions[RALLY]:
            self.rally_enu_m = rally.rally_points_enu(self.protocol.plans[RALLY], self.frames)
        self._plan_versions = dict(versions)

    def set_setpoint(self, msg: Any) -> None:
        """Store an offboard SET_POSITION_TARGET_LOCAL_NED if its used fields are finite.

        Frame LOCAL_NED (1), or BODY_NED (8): positions as LOCAL_NED, velocities forward/right/down in the body
        frame (MAVSDK's ``set_velocity_body``), turned into NED with the current heading.
        """
        mask = int(msg.type_mask)
        pos = None if mask & 0b111 else (float(msg.x), float(msg.y), float(msg.z))
        vel = None if mask & 0b111000 else (float(msg.vx), float(msg.vy), float(msg.vz))
        if vel is not None and int(msg.coordinate_frame) == 8:
            cos_y, sin_y = math.cos(self.state.yaw_rad), math.sin(self.state.yaw_rad)
            vel = (vel[0] * cos_y - vel[1] * sin_y, vel[0] * sin_y + vel[1] * cos_y, vel[2])
        yaw = None if mask & 1024 or not math.isfinite(msg.yaw) else float(msg.yaw)  # NaN yaw: no yaw wanted
        used = [*(pos or ()), *(vel or ())]
        if not all(math.isfinite(v) for v in used) or (pos is None and vel is None):
            self._clamp_event("offboard setpoint ignored: non-finite or empty")
            return
        if pos is not None:
            clamped = self.clamp_ned(np.asarray(pos))
            if float(np.linalg.norm(clamped - np.asarray(pos))) > 1e-6:
                self._clamp_event("offboard position clamped into the bounds")
            pos = (float(clamped[0]), float(clamped[1]), float(clamped[2]))
        if vel is not None and math.sqrt(sum(v * v for v in vel)) > self.vparams.max_speed_mps:
            self._clamp_event("offboard velocity above max_speed_mps: clipped")
        self.setpoint = flight.Setpoint(pos_ned_m=pos, vel_ned_mps=vel, yaw_rad=yaw, received_s=self.t_s)
        self.setpoint_msg = msg

    def _clamp_event(self, detail: str) -> None:
        if self.t_s - self._last_clamp_event_s >= 1.0:
            self._last_clamp_event_s = self.t_s
            self.event("limit_clamp", detail=detail)

    # -- tick ---------------------------------------------------------------------------------------------------

    def on_tick(self, now_s: float) -> list[Outgoing]:
        """Advance the simulation to ``now_s`` (in whole steps) and return the broadcasts due."""
        out: list[Outgoing] = []
        while self.t_s + 0.5 * self.dt_s <= now_s:
            out.extend(self._step_once())
        return out

    def _guidance(self) -> tuple[FloatArray, str, list[int]]:
        pos, mode, p = self.pos(), self.mode, self.params
        cruise = self.speed_override_mps or p.get("MPC_XY_CRUISE")
        if not self.state.armed:
            return np.zeros(3), "hold", []
        if self.terminated:
            return fence_guard.termination_velocity(self), "landing", []
        if mode == Mode.TAKEOFF:
            return (
                flight.takeoff_velocity(pos, self.takeoff_down_m, p.get("MPC_TKO_SPEED"), self.vparams),
                "takeoff",
                [],
            )
        if mode == Mode.LAND:
            vel = flight.land_velocity(pos, pos[:2], p.get("MPC_LAND_SPEED"), self.vparams, self.dt_s)
            return vel, "landing", []
        if mode == Mode.RTL:
            speeds = (cruise, p.get("MPC_LAND_SPEED"))
            vel, self.rtl_landing = flight.rtl_velocity(
                pos, self.rtl_down_m, self.rtl_landing, speeds, self.vparams, home_ne_m=self.rtl_home_ne_m
            )
            return vel, "landing" if self.rtl_landing else "cruise", []
        if mode == Mode.ORBIT and self.orbit is not None:
            turn = self.orbit.update(pos, np.asarray(self.state.vel_ned_mps), cruise, self.vparams, self.dt_s)
            self.heading = (turn.yaw_rad, turn.heading_free)
            return turn.vel_ned_mps, "cruise", []
        if mode == Mode.OFFBOARD:
            gains = (p.get("MPC_XY_P"), p.get("MPC_Z_P"))
            vel = flight.offboard_velocity(pos, self.setpoint, p.get("MPC_XY_VEL_MAX"), self.vparams, gains)
            return vel, "cruise", []
        if mode == Mode.MISSION:
            result = self.mission.update(
                pos, np.asarray(self.state.vel_ned_mps), self.state.landed, self.t_s, cruise, self.vparams
            )
            if result.rtl:
                self.set_mode(Mode.RTL, reason="mission RTL item")
            return result.vel_ned_mps, result.phase, list(result.reached)
        if self.state.landed or self.hold_target is None:
            return np.zeros(3), "hold", []
        return flight.hold_velocity(pos, self.hold_target, self.hold_speed_mps or cruise, self.vparams), "hold", []

    def _step_once(self) -> list[Outgoing]:
        self.heading = (None, False)
        vel, phase, reached = self._guidance()
        vertical = phase in ("takeoff", "landing")
        if not vertical and self.phase in ("takeoff", "landing") and not self._vertically_settled():
            # A vertical phase was cut short (e.g. Hold during a landing): first stop the vertical motion,
            # still reported as take-off/landing, so the pitch limit is never broken in level flight.
            vel, phase, vertical = np.zeros(3), self.phase, True
        yaw, free = self.heading
        if self.mode == Mode.OFFBOARD and self.setpoint is not None:
            yaw = self.setpoint.yaw_rad
        command = Command(
            vel_ned_mps=(float(vel[0]), float(vel[1]), float(vel[2])),
            vertical_ok=vertical,
            yaw_rad=yaw,
            armed=self.state.armed,
            heading_free=free,
        )
        self.prev_vel = np.asarray(self.state.vel_ned_mps)
        self.state = step(self.state, command, self.dt_s, self.vparams)
        self._ticks += 1
        self.accel = (np.asarray(self.state.vel_ned_mps) - self.prev_vel) / self.dt_s
        self.phase = phase
        out = [Outgoing(msg=commands.item_reached(seq)) for seq in reached]
        self._after_step()
        out.extend(self.pending)
        self.pending.clear()
        out.extend(self.protocol.on_tick(self.t_s))
        self._drain_protocol()
        out.extend(self._streams())
        if self._ticks % self._log_every == 0:
            self.records.append(self.log_record())
        return out

    def _after_step(self) -> None:
        safety.check_transitions(self)
        safety.check_fence(self)
        fence_guard.check_plan_fence(self)
        safety.check_collisions(self)

    def _vertically_settled(self) -> bool:
        return abs(self.state.vel_ned_mps[2]) <= self.vparams.max_accel_mps2 * self.dt_s

    def landed_state(self) -> LandedState:
        if self.state.landed:
            return LandedState.ON_GROUND
        if self.phase == "takeoff":
            return LandedState.TAKEOFF
        if self.phase == "landing":
            return LandedState.LANDING
        return LandedState.IN_AIR

    def mission_current(self) -> tuple[int, int, int]:
        total = self.mission.total
        return (self.mission.current if total else 0, total, self.mission.state)

    def snapshot(self, *, adsb: bool = True) -> Snapshot:
        """The telemetry snapshot now; ``adsb``: include the ADS-B reports due now (``sim.observe.adsb_tracks``)."""
        return observe.snapshot(self, adsb=adsb)

    def log_record(self) -> dict[str, Any]:
        return observe.log_record(self)

    def _streams(self) -> list[Outgoing]:
        names = self.streams.due(self.t_s)
        status = (self.mode, self.state.armed, self.landed_state())
        if status != self._last_status:
            # on change, at once and first: clients see the new mode / landed state before any motion in it
            names = [
                "EXTENDED_SYS_STATE",
                "HEARTBEAT",
                *(n for n in names if n not in ("EXTENDED_SYS_STATE", "HEARTBEAT")),
            ]
        self._last_status = status
        current = self.mission_current()
        if current != self._last_mission_current and "MISSION_CURRENT" not in names:
            names.append("MISSION_CURRENT")
        self._last_mission_current = current
        if not names:
            return []
        snap = self.snapshot(adsb="ADSB_VEHICLE" in names)
        return [Outgoing(msg=msg) for name in names for msg in build(name, snap)]
