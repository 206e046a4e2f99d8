"""The ground loop of an offboard flight as a sans-I/O machine: ``start``/``on_message``/``on_tick``/``outcome``.

Phases: CONNECT (the vehicle's HEARTBEAT) -> SETUP (LOCAL_POSITION_NED at ``position_rate_hz`` by
SET_MESSAGE_INTERVAL; the vehicle's local origin in the plan's ENU frame from one LOCAL_POSITION_NED and one
GLOBAL_POSITION_INT; Hold first when the vehicle sits in LAND or RTL, where PX4 refuses to arm) -> ARM ->
TAKEOFF (to the altitude of the path's first point) -> PRESTREAM (position + velocity + yaw setpoints, type mask
2496, for ``prestream_s``: PX4 wants a stream before OFFBOARD) -> OFFBOARD (DO_SET_MODE) -> FOLLOW (the avoider,
one setpoint per control tick) -> LAND (NAV_LAND at the goal) -> done.

Clock: every timer runs on the **vehicle's** clock (``vehicle_link.ControlClock`` over ``time_boot_ms``), so a
simulator at ``--speedup 10`` is flown exactly as at speedup 1; ``now_s`` arguments are local times. The own state
is LOCAL_POSITION_NED stamped with its own ``time_boot_ms``; moving obstacles are ADSB_VEHICLE tracks only
(back-dated by ``tslc``), sized by the plan's registry.

Outcomes (``FlightOutcome.code``): 0 landed within ``land_accept_m`` of the goal without a collision report,
1 another failure (collision reported, landed off the goal, link lost, time out), 3 plan not ``exact``, 4 no
vehicle, 5 the vehicle refused arming, take-off or OFFBOARD, 6 offboard lost (the vehicle left OFFBOARD: its
failsafe), 7 a HOLD that did not recover within ``hold_timeout_s`` (Hold commanded), 130 stopped by the operator
(``stop``: streaming stops and Hold is commanded).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from msf_gcs.flight.avoiders import Avoider
from msf_gcs.flight.plan import FlightPlan
from planners import ApfCommand, ApfMode, OwnState, Tracks
from planners.apf_kernels import nearest_static
from vehicle_link import (
    Command,
    CommandTimings,
    ControlClock,
    Heartbeat,
    OffboardStreamer,
    Peer,
    PositionVelocityTargetNed,
    Telemetry,
    Traffic,
    geodetic_to_enu,
)
from vehicle_link.command import (
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_SET_MODE,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    PX4_MODES,
)
from vehicle_link.heartbeat import is_autopilot_heartbeat

__all__ = ["FlightConfig", "FlightController", "FlightEvent", "FlightOutcome", "Phase"]

log = logging.getLogger(__name__)

LOCAL_POSITION_NED_ID = 32
# the setpoint stream keeps its grid after a wake-up up to this many periods late (a loaded machine, a simulator
# at --speedup 10: 5 ms of wall time per period); the missed setpoints go out on the next ticks
CATCH_UP_PERIODS = 3.0
# GPS_RAW_INT, ATTITUDE_QUATERNION, VFR_HUD, POSITION_TARGET_LOCAL_NED, ALTITUDE, BATTERY_STATUS: unused here
UNUSED_STREAM_IDS = (24, 31, 74, 85, 141, 147)
ON_GROUND = 1
_NO_ARMING_MODES = frozenset({"LAND", "RTL"})

OK, FAILED, NOT_EXACT, NO_VEHICLE, REFUSED, OFFBOARD_LOST, HOLD_TIMEOUT, STOPPED = 0, 1, 3, 4, 5, 6, 7, 130


class Phase(Enum):
    CONNECT = "connect"
    SETUP = "setup"
    ARM = "arm"
    TAKEOFF = "takeoff"
    PRESTREAM = "prestream"
    OFFBOARD = "offboard"
    FOLLOW = "follow"
    LAND = "land"
    STOPPING = "stopping"
    ENDED = "ended"


@dataclass(frozen=True, kw_only=True)
class FlightConfig:
    """Rates, timeouts and ids of a flight (vehicle-time seconds)."""

    rate_hz: float = 20.0
    position_rate_hz: float = 50.0
    connect_timeout_s: float = 10.0
    setup_timeout_s: float = 10.0
    takeoff_timeout_s: float = 60.0
    prestream_s: float = 1.0
    land_accept_m: float = 1.0
    hold_timeout_s: float = 30.0
    flight_timeout_s: float | None = None  # default: 4 x the path at cruise speed + 60 s
    landing_timeout_s: float = 60.0
    link_lost_s: float = 3.0
    depart_s: float | None = None  # hold at the start until this vehicle time (a benchmark episode's departure)
    land: bool = True  # False: the flight ends at the goal, hovering (the benchmark's episodes)
    quiet_streams: bool = False  # ask the vehicle to stop the streams the loop does not read (the benchmark)
    system_id: int = 246  # as vehicle_link.LinkConfig: never MAVSDK's 245/190 or QGroundControl's 255/190
    component_id: int = 195
    command: CommandTimings = field(default_factory=CommandTimings)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 20.0 <= self.rate_hz <= 50.0):
            raise ValueError(f"--rate-hz: must be in [20, 50], got {self.rate_hz:g}")
        if not 1.0 <= self.position_rate_hz <= 200.0:
            raise ValueError(f"position_rate_hz: must be in [1, 200], got {self.position_rate_hz:g}")
        for name in ("connect_timeout_s", "setup_timeout_s", "takeoff_timeout_s", "hold_timeout_s", "link_lost_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True, kw_only=True)
class FlightOutcome:
    code: int
    reason: str  # one line

    @property
    def ok(self) -> bool:
        return self.code == OK


@dataclass(frozen=True, kw_only=True)
class FlightEvent:
    t_s: float  # vehicle time
    kind: str  # phase, avoider, collision, statustext, setpoint_stall, outcome
    detail: str = ""


def _enu_of_ned(ned: tuple[float, float, float]) -> npt.NDArray[np.float64]:
    return np.array([ned[1], ned[0], -ned[2]], dtype=np.float64)


class FlightController:
    """One flight of ``plan`` with ``avoider`` (see the module docstring)."""

    def __init__(self, plan: FlightPlan, avoider: Avoider, config: FlightConfig | None = None) -> None:
        self.plan = plan
        self.avoider = avoider
        self.config = config or FlightConfig()
        self.clock = ControlClock()
        self.heartbeat = Heartbeat()
        self.telemetry = Telemetry()
        self.traffic = Traffic(expire_s=5.0)
        self.phase = Phase.CONNECT
        self.outcome: FlightOutcome | None = None
        self.events: list[FlightEvent] = []
        self.peer: Peer | None = None
        self.streamer: OffboardStreamer | None = None
        self._command: Command | None = None
        self._command_name = ""
        self._phase_since = math.nan
        self._started_local = math.nan
        self._period = 1.0 / self.config.rate_hz
        self._next_tick = -math.inf
        self._origin_enu: npt.NDArray[np.float64] | None = None
        self._local: tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None  # t, pos, vel (ENU)
        self._global_enu: npt.NDArray[np.float64] | None = None
        self._tracks: dict[int, tuple[str, npt.NDArray[np.float64], npt.NDArray[np.float64], float, float]] = {}
        self._seen_offboard = False
        self._hold_since: float | None = None
        self._last_setpoint: ApfCommand | None = None
        self._pending: FlightOutcome | None = None
        self._last_rx_local = math.nan
        self._quieted = 0
        self._left_landing_mode = False
        self.collisions: list[str] = []
        self.mode = ApfMode.TRACK
        # flight record, for the summary
        self.track_enu: list[tuple[float, float, float, float]] = []
        self.setpoint_times: list[float] = []
        self.min_static_m = math.inf
        self.min_dynamic_m = math.inf
        self.follow_start_s = math.nan
        self.follow_end_s = math.nan
        self.takeoff_s = math.nan
        self.landed_s = math.nan
        self.goal_distance_m = math.nan
        self.recorder: Callable[[dict[str, Any]], None] | None = None  # one record per control tick in FOLLOW

    # -- the machine ------------------------------------------------------------------------------------------

    def start(self, now_s: float) -> list[Any]:
        self._started_local = now_s
        t = self.clock.now(now_s)
        self._set_phase(Phase.CONNECT, t)
        if self.plan.unflyable_reason is not None:
            self._end(NOT_EXACT, f"plan not flown: {self.plan.unflyable_reason}", t)
            return []
        return self.heartbeat.start(t)

    def vehicle_time(self, now_s: float) -> float:
        return self.clock.now(now_s)

    def next_wakeup(self, now_s: float) -> float:
        """The local time of the next control tick."""
        due = self._next_tick
        if self.streamer is not None and self.streamer.streaming:
            due = min(due, self.streamer.next_due_s)
        return self.clock.local_at(due, now_s) if math.isfinite(due) else now_s

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        kind = msg.get_type()
        if kind == "ADSB_VEHICLE":
            self._on_adsb(msg, self.clock.now(now_s))
            return []
        if self.peer is None:
            if not is_autopilot_heartbeat(msg):
                return []
            self.peer = Peer(
                own_system=self.config.system_id,
                own_component=self.config.component_id,
                target_system=msg.get_srcSystem(),
                target_component=msg.get_srcComponent(),
            )
            self.heartbeat.target_system = self.peer.target_system
        if msg.get_srcSystem() != self.peer.target_system:
            return []
        synced = self.clock.synced
        self._last_rx_local = now_s
        self.clock.on_message(msg, now_s)
        t = self.clock.now(now_s)
        if not synced and self.clock.synced:
            self._resync(t)
        self.heartbeat.on_message(msg, t)
        self.telemetry.on_message(msg, t)
        if kind == "LOCAL_POSITION_NED":
            self._on_local(msg)
        elif kind == "GLOBAL_POSITION_INT" and self._global_enu is None:
            self._global_enu = np.asarray(
                geodetic_to_enu(msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0, self.plan.home), dtype=np.float64
            )
        elif kind == "STATUSTEXT":
            self._on_statustext(msg, t)
        out: list[Any] = []
        if self._command is not None:
            out += self._command.on_message(msg, t)
        if self.streamer is not None:
            out += self.streamer.on_message(msg, t)
        return out

    def on_tick(self, now_s: float) -> list[Any]:
        t = self.clock.now(now_s)
        out = self.heartbeat.on_tick(t)
        if self.phase == Phase.ENDED:
            return out
        if self._command is not None:
            out += self._command.on_tick(t)
        if t + 1e-9 >= self._next_tick:
            self._next_tick = self._next_tick + self._period if t - self._next_tick < self._period else t + self._period
            out += self._advance(t, now_s)
        if self.streamer is not None and self.streamer.streaming:
            sent = self.streamer.on_tick(t)
            if sent:
                self.setpoint_times.append(t)
            out += sent
        return out

    def stop(self, now_s: float) -> list[Any]:
        """The operator stops the flight: stop streaming and command Hold (outcome 130 once acknowledged)."""
        t = self.clock.now(now_s)
        if self.phase in (Phase.ENDED, Phase.STOPPING):
            return []
        self._stop_streaming()
        if self.peer is None or self.phase in (Phase.CONNECT, Phase.SETUP, Phase.ARM):
            self._end(STOPPED, "stopped by the operator before take-off", t)
            return []
        return self._abort(STOPPED, "stopped by the operator: streaming stopped", t)

    def _resync(self, t: float) -> None:
        """The clock switched from local time to the vehicle's: restart the timers on the new time base."""
        self._next_tick = -math.inf
        self._phase_since = t
        self.heartbeat.start(t)
        if self.heartbeat.last is not None:
            self.heartbeat.last = replace(self.heartbeat.last, received_s=t)

    # -- inputs -----------------------------------------------------------------------------------------------

    def _on_local(self, msg: Any) -> None:
        pos = _enu_of_ned((msg.x, msg.y, msg.z))
        vel = _enu_of_ned((msg.vx, msg.vy, msg.vz))
        if self._origin_enu is None:
            if self._global_enu is None:
                return
            self._origin_enu = self._global_enu - pos
        t = msg.time_boot_ms / 1000.0
        enu = self._origin_enu + pos
        if self._local is not None and t <= self._local[0]:
            return
        self._local = (t, enu, vel)
        if self.phase in (Phase.FOLLOW, Phase.LAND, Phase.TAKEOFF, Phase.PRESTREAM, Phase.OFFBOARD):
            self.track_enu.append((t, float(enu[0]), float(enu[1]), float(enu[2])))
            world = self.avoider_world()
            if world is not None:
                d, _, _, _ = nearest_static(float(enu[0]), float(enu[1]), float(enu[2]), *world)
                self.min_static_m = min(self.min_static_m, d)

    def avoider_world(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]] | None:
        world = getattr(self.avoider, "world", None)
        return None if world is None else (world.kinds, world.params)

    def _on_adsb(self, msg: Any, t: float) -> None:
        self.traffic.on_message(msg, t)
        track = self.traffic.latest(int(msg.ICAO_address))
        if track is None or not math.isfinite(track.alt_amsl_m):
            return
        pos = np.asarray(track.pos_enu_m(self.plan.home), dtype=np.float64)
        vel = np.asarray(track.vel_enu_mps(), dtype=np.float64)
        radius = self.plan.registry.radius_m(track.callsign)
        self._tracks[track.icao_address] = (track.callsign, pos, vel, radius, track.updated_s)

    def _on_statustext(self, msg: Any, t: float) -> None:
        text = msg.text.decode("utf-8", "replace") if isinstance(msg.text, bytes) else str(msg.text)
        text = text.rstrip("\x00")
        if "COLLISION" in text.upper():
            self.collisions.append(text)
            self._event("collision", text, t)
        elif int(msg.severity) <= 4:
            self._event("statustext", text, t)

    def current_tracks(self, t: float) -> Tracks:
        live = {k: v for k, v in self._tracks.items() if t - v[4] <= self.traffic.expire_s}
        self._tracks = live
        if not live:
            return Tracks.empty()
        rows = [live[k] for k in sorted(live)]
        return Tracks(
            ids=tuple(r[0] for r in rows),
            pos_enu_m=np.array([r[1] for r in rows]),
            vel_enu_mps=np.array([r[2] for r in rows]),
            radius_m=np.array([r[3] for r in rows]),
            t_s=np.array([r[4] for r in rows]),
        )

    # -- phases -----------------------------------------------------------------------------------------------

    def _event(self, kind: str, detail: str, t: float) -> None:
        self.events.append(FlightEvent(t_s=t, kind=kind, detail=detail))

    def _set_phase(self, phase: Phase, t: float) -> None:
        self.phase, self._phase_since = phase, t
        self._event("phase", phase.value, t)

    def _end(self, code: int, reason: str, t: float) -> None:
        self._stop_streaming()
        self.outcome = FlightOutcome(code=code, reason=reason)
        self.phase = Phase.ENDED
        self._event("outcome", f"{code}: {reason}", t)

    def _abort(self, code: int, reason: str, t: float) -> list[Any]:
        """End a flight that is (or may be) in OFFBOARD: stop streaming and command Hold first, never leaving the
        vehicle in OFFBOARD without setpoints; the outcome is set once Hold is acknowledged (or after 5 s)."""
        self._stop_streaming()
        self._pending = FlightOutcome(code=code, reason=reason)
        self._set_phase(Phase.STOPPING, t)
        return self._send_command("hold", MAV_CMD_DO_SET_MODE, (1.0, *map(float, PX4_MODES["HOLD"])), t)

    def _stop_streaming(self) -> None:
        if self.streamer is not None:
            self.streamer.stop()

    def _send_command(self, name: str, command: int, params: tuple[float, ...], t: float) -> list[Any]:
        assert self.peer is not None
        self._command = Command(command, params, peer=self.peer, timings=self.config.command)
        self._command_name = name
        return self._command.start(t)

    def _command_done(self) -> tuple[bool, str | None]:
        """(finished, error text) of the running command."""
        if self._command is None or self._command.outcome is None:
            return False, None
        error = self._command.outcome.error
        self._command = None
        return True, None if error is None else str(error)

    def _elapsed(self, t: float) -> float:
        return t - self._phase_since

    def _advance(self, t: float, now_s: float) -> list[Any]:
        handler = {
            Phase.CONNECT: self._connect,
            Phase.SETUP: self._setup,
            Phase.ARM: self._arm,
            Phase.TAKEOFF: self._takeoff,
            Phase.PRESTREAM: self._prestream,
            Phase.OFFBOARD: self._offboard,
            Phase.FOLLOW: self._follow,
            Phase.LAND: self._land,
            Phase.STOPPING: self._stopping,
        }[self.phase]
        silence = self.heartbeat.silence_s(t)
        quiet_local = now_s - self._last_rx_local  # a stalled ground process is not a lost link
        if self.phase not in (Phase.CONNECT, Phase.STOPPING) and min(silence, quiet_local) > self.config.link_lost_s:
            self._end(FAILED, f"link lost: no HEARTBEAT for {silence:.1f} s", t)
            return []
        return handler(t, now_s)

    def _connect(self, t: float, now_s: float) -> list[Any]:
        if self.peer is not None and self.heartbeat.last is not None:
            self._set_phase(Phase.SETUP, t)
            interval_us = 1e6 / self.config.position_rate_hz
            return self._send_command(
                "position rate", MAV_CMD_SET_MESSAGE_INTERVAL, (float(LOCAL_POSITION_NED_ID), interval_us), t
            )
        if now_s - self._started_local >= self.config.connect_timeout_s:
            self._end(NO_VEHICLE, f"no vehicle: no HEARTBEAT within {self.config.connect_timeout_s:g} s", t)
        return []

    def _setup(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if done and error is not None and self._command_name == "hold":
            self._end(REFUSED, f"vehicle refused Hold (to leave {self.telemetry.snapshot.mode} for arming): {error}", t)
            return []
        if done and error is not None:
            log.warning("SET_MESSAGE_INTERVAL refused (%s): flying with the vehicle's own rate", error)
            self._event("statustext", f"stream rate not set: {error}", t)
        if done and self.config.quiet_streams and self._quieted < len(UNUSED_STREAM_IDS):
            stream = UNUSED_STREAM_IDS[self._quieted]
            self._quieted += 1
            return self._send_command("quiet", MAV_CMD_SET_MESSAGE_INTERVAL, (float(stream), -1.0), t)
        if self._command is None and self._local is not None and self._origin_enu is not None:
            if self.telemetry.snapshot.mode in _NO_ARMING_MODES and not self._left_landing_mode:
                # PX4 refuses to arm in LAND or RTL (where the last flight ended): Hold first
                self._left_landing_mode = True
                return self._send_command("hold", MAV_CMD_DO_SET_MODE, (1.0, *map(float, PX4_MODES["HOLD"])), t)
            self._set_phase(Phase.ARM, t)
            return self._send_command("arm", MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0), t)
        if self._elapsed(t) > self.config.setup_timeout_s:
            self._end(FAILED, "no LOCAL_POSITION_NED and GLOBAL_POSITION_INT from the vehicle", t)
        return []

    def _arm(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if not done:
            return []
        if error is not None:
            self._end(REFUSED, f"vehicle refused arming: {error}", t)
            return []
        self._set_phase(Phase.TAKEOFF, t)
        self.takeoff_s = t
        alt_amsl = self.plan.home.alt_amsl_m + float(self.plan.path_enu_m[0][2])
        return self._send_command("takeoff", MAV_CMD_NAV_TAKEOFF, (math.nan,) * 6 + (alt_amsl,), t)

    def _takeoff(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if done and error is not None:
            self._end(REFUSED, f"vehicle refused take-off: {error}", t)
            return []
        target_z = float(self.plan.path_enu_m[0][2])
        if self._command is None and self._local is not None:
            _, pos, vel = self._local
            settled = abs(pos[2] - target_z) < 0.2 and float(np.linalg.norm(vel)) < 0.2
            if settled and self.telemetry.snapshot.mode != "TAKEOFF":
                return self._start_stream(t)
        if self._elapsed(t) > self.config.takeoff_timeout_s:
            self._end(FAILED, f"take-off to {target_z:.1f} m did not complete", t)
        return []

    def _start_stream(self, t: float) -> list[Any]:
        assert self.peer is not None and self._local is not None
        _, pos, _ = self._local
        self._set_phase(Phase.PRESTREAM, t)
        self.streamer = OffboardStreamer(
            peer=self.peer, rate_hz=self.config.rate_hz, send_on_change=False, catch_up_periods=CATCH_UP_PERIODS
        )
        hold = ApfCommand(pos_enu_m=pos.copy(), vel_enu_mps=np.zeros(3), heading_rad=self._yaw())
        self.streamer.set_setpoint(self._setpoint(hold), t)
        self.setpoint_times.append(t)
        return self.streamer.start(t)

    def _yaw(self) -> float:
        yaw = self.telemetry.snapshot.yaw_rad
        return yaw if math.isfinite(yaw) else 0.0

    def _setpoint(self, command: ApfCommand) -> PositionVelocityTargetNed:
        assert self._origin_enu is not None
        rel = command.pos_enu_m - self._origin_enu
        v = command.vel_enu_mps
        return PositionVelocityTargetNed(
            north_m=float(rel[1]),
            east_m=float(rel[0]),
            down_m=float(-rel[2]),
            north_mps=float(v[1]),
            east_mps=float(v[0]),
            down_mps=float(-v[2]),
            yaw_rad=float(command.heading_rad),
        )

    def _prestream(self, t: float, now_s: float) -> list[Any]:
        if self._elapsed(t) < self.config.prestream_s:
            return []
        self._set_phase(Phase.OFFBOARD, t)
        return self._send_command("offboard", MAV_CMD_DO_SET_MODE, (1.0, *map(float, PX4_MODES["OFFBOARD"])), t)

    def _offboard(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if not done:
            return []
        if error is not None:
            return self._abort(REFUSED, f"vehicle refused OFFBOARD: {error}", t)
        self._set_phase(Phase.FOLLOW, t)
        return self._follow(t, now_s)

    def _flight_timeout(self) -> float:
        if self.config.flight_timeout_s is not None:
            return self.config.flight_timeout_s
        cruise = self.plan.scenario.vehicle.cruise_speed_mps
        return 4.0 * self.plan.length_m / cruise + 60.0

    def _follow(self, t: float, now_s: float) -> list[Any]:
        mode = self.telemetry.snapshot.mode
        if mode == "OFFBOARD":
            self._seen_offboard = True
        elif self._seen_offboard:
            self._end(OFFBOARD_LOST, f"offboard lost: the vehicle switched to {mode}", t)
            return []
        if self._local is None or self.streamer is None:
            return []
        if self.config.depart_s is not None and t < self.config.depart_s:
            return []  # holding at the start (the prestream setpoint) until the departure time
        if not math.isfinite(self.follow_start_s):
            self.follow_start_s = t
        sample_t, pos, vel = self._local
        own = OwnState(pos_enu_m=pos, vel_enu_mps=vel, t_s=sample_t)
        tracks = self.current_tracks(t)
        if len(tracks):
            ages = np.maximum(t - tracks.t_s, 0.0)
            now_pos = tracks.pos_enu_m + tracks.vel_enu_mps * ages[:, None]
            gaps = np.linalg.norm(now_pos - pos, axis=1) - tracks.radius_m
            self.min_dynamic_m = min(self.min_dynamic_m, float(gaps.min()))
        result = self.avoider.step(own, tracks, t)
        for event in result.events:
            self._event("avoider", f"{event.kind} {event.detail}".strip(), t)
        self.mode = result.mode
        self._last_setpoint = result.command
        if self.recorder is not None:
            self.recorder(self._record(t, own, tracks, result.command))
        self.streamer.set_setpoint(self._setpoint(result.command), t)
        if result.mode == ApfMode.HOLD:
            self._hold_since = t if self._hold_since is None else self._hold_since
            if t - self._hold_since >= self.config.hold_timeout_s:
                return self._abort(HOLD_TIMEOUT, f"HOLD did not recover within {self.config.hold_timeout_s:g} s", t)
        else:
            self._hold_since = None
        if result.mode == ApfMode.DONE:
            self.follow_end_s = t
            if not self.config.land:
                self.goal_distance_m = float(np.linalg.norm(pos - self.plan.goal_enu_m))
                return self._abort(OK, f"at the goal ({self.goal_distance_m:.2f} m), not landing", t)
            self._set_phase(Phase.LAND, t)
            return self._send_command("land", MAV_CMD_NAV_LAND, (math.nan,) * 7, t)
        if t - self.follow_start_s > self._flight_timeout():
            return self._abort(FAILED, f"time out: not at the goal after {self._flight_timeout():.0f} s", t)
        return []

    def _record(self, t: float, own: OwnState, tracks: Tracks, command: ApfCommand) -> dict[str, Any]:
        return {
            "t": round(t, 3),
            "mode": self.mode.value,
            "pos_enu_m": [round(float(v), 4) for v in own.pos_enu_m],
            "vel_enu_mps": [round(float(v), 4) for v in own.vel_enu_mps],
            "own_age_s": round(t - own.t_s, 3),
            "setpoint_enu_m": [round(float(v), 4) for v in command.pos_enu_m],
            "setpoint_vel_enu_mps": [round(float(v), 4) for v in command.vel_enu_mps],
            "tracks": {i: [round(float(v), 3) for v in p] for i, p in zip(tracks.ids, tracks.pos_enu_m, strict=True)},
        }

    def status(self) -> dict[str, Any]:
        """A small live view for progress displays and the REST service."""
        pos = self._local[1] if self._local is not None else None
        goal = self.plan.goal_enu_m
        return {
            "phase": self.phase.value,
            "mode": self.mode.value,
            "t_s": round(self.clock.last_boot_s, 2) if self.clock.synced else None,
            "pos_enu_m": None if pos is None else [round(float(v), 2) for v in pos],
            "goal_distance_m": None if pos is None else round(float(np.linalg.norm(goal - pos)), 2),
            "tracks": len(self._tracks),
            "replans": self.avoider.stats.replans,
            "outcome": None if self.outcome is None else {"code": self.outcome.code, "reason": self.outcome.reason},
        }

    def _land(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if done and error is not None:
            self._end(REFUSED, f"vehicle refused landing: {error}", t)
            return []
        if done:
            self._stop_streaming()  # the vehicle is in LAND now: no more setpoints
        landed = self.telemetry.snapshot.landed_state == ON_GROUND and self._local is not None
        if landed and self._command is None:
            assert self._local is not None
            _, pos, _ = self._local
            self.landed_s = t
            self.goal_distance_m = float(np.hypot(*(pos[:2] - self.plan.goal_enu_m[:2])))
            if self.collisions:
                self._end(FAILED, f"landed, but the vehicle reported a collision: {self.collisions[0]}", t)
            elif self.goal_distance_m > self.config.land_accept_m:
                self._end(FAILED, f"landed {self.goal_distance_m:.2f} m from the goal", t)
            else:
                self._end(OK, f"landed {self.goal_distance_m:.2f} m from the goal", t)
        elif self._elapsed(t) > self.config.landing_timeout_s:
            self._end(FAILED, "landing did not complete", t)
        return []

    def _stopping(self, t: float, now_s: float) -> list[Any]:
        done, error = self._command_done()
        if done or self._elapsed(t) > 5.0:
            pending = self._pending or FlightOutcome(code=STOPPED, reason="stopped")
            detail = "Hold commanded" if done and error is None else f"Hold not confirmed ({error or 'no answer'})"
            self._end(pending.code, f"{pending.reason}; {detail}", t)
        return []
