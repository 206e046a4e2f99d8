"""The mission broker: takes the mission protocol a GCS addresses to the autopilot, plans it, flies it dense.

It is one channel of the gateway's router (``Role.SERVICE``, not learning, not routed): the router diverts to it
the GCS frames :meth:`MissionBroker.wants` and, while a brokered mission is on the vehicle, the vehicle's
MISSION_CURRENT / MISSION_ITEM_REACHED (:meth:`MissionBroker.wants_progress`). Its answers go to GCS channels
only, as the autopilot (``S/1``) for mission messages and as component 195 (``MAV_COMP_ID_PATHPLANNER``) of the
vehicle's system for STATUSTEXT and its 1 Hz HEARTBEAT (type ONBOARD_CONTROLLER).

Upload pipeline (``../shared/design/service.md`` 1.6): :class:`vehicle_link.MissionServer` checks each item
(:class:`~msf_gcs.gateway.checks.ItemChecks`) and holds the final ACK; then every leg is planned in parallel on
the executor, the dense mission is built and verified exactly, uploaded with ``VehicleLink.upload_mission``
(lossy-proof), and the GCS's final MISSION_ACK is the vehicle's result. With ``ack="planned"`` the GCS is
acknowledged once planning succeeded and hears the vehicle's outcome by STATUSTEXT. Nothing reaches the vehicle
before every check passed, and PX4 (and the simulator) replace a mission atomically, so the vehicle's stored
mission is unchanged in every failure case.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from msf_gcs.gateway.checks import ItemChecks
from msf_gcs.gateway.fence_zones import fence_of_items, outside_inclusion, with_exclusions, zone_of_waypoint
from msf_gcs.gateway.legs import DenseMission, build_dense, legs_of
from msf_gcs.gateway.planning import clearance_rounder, flight_segments, plan_legs, verify_dense
from planners import PlanStatus, Scenario
from planners.world import CollisionChecker, build_world
from sim.fence import Fence
from vehicle_link import (
    ClearRequested,
    Frame,
    LinkError,
    MissionError,
    MissionItem,
    MissionRejected,
    MissionServer,
    MissionTimeout,
    MissionType,
    Rejection,
    Role,
    ServerTimings,
    UploadEnded,
    UploadReceived,
    VehicleLink,
)
from vehicle_link.mavlink import dialect

__all__ = ["BrokerOptions", "BrokeredMission", "MissionBroker"]

_log = logging.getLogger(__name__)

ACCEPTED, ERROR, INVALID = 0, 1, 5
NO_SPACE = 4
SEVERITY_CRITICAL, SEVERITY_ERROR, SEVERITY_NOTICE, SEVERITY_INFO = 2, 3, 5, 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
UPLOAD_IDS = frozenset({44, 39, 73, 45})  # MISSION_COUNT, MISSION_ITEM, MISSION_ITEM_INT, MISSION_CLEAR_ALL
DOWNLOAD_IDS = frozenset({43, 40, 51, 47})  # MISSION_REQUEST_LIST, MISSION_REQUEST, MISSION_REQUEST_INT, MISSION_ACK
MISSION_SET_CURRENT = 41
COMMAND_INT, COMMAND_LONG = 75, 76
MAV_CMD_DO_SET_MISSION_CURRENT = 224
_SET_CURRENT_IDS = frozenset({MISSION_SET_CURRENT, COMMAND_INT, COMMAND_LONG})
MISSION_CURRENT = 42
MISSION_ITEM_REACHED = 46


@dataclass(frozen=True, kw_only=True)
class BrokerOptions:
    """``ack``: ``vehicle`` (the final ACK is the vehicle's) or ``planned`` (ACK once planned, for MAVSDK's
    2.5 s budget); ``readback``: what a GCS downloads, ``sparse`` (what it uploaded) or ``dense``; ``fence``:
    ``obstacles`` plans around the exclusion zones of the fence the vehicle holds (:mod:`.fence_zones`), ``pass``
    leaves the fence to the vehicle."""

    ack: str = "vehicle"
    readback: str = "sparse"
    planner: str = "msf-mtpo"
    max_items: int = 100
    service_component: int = 195
    tick_s: float = 0.02
    quantisation_m: float = 0.01
    fence: str = "pass"
    timings: ServerTimings = field(default_factory=ServerTimings)

    def __post_init__(self) -> None:
        if self.ack not in ("vehicle", "planned"):
            raise ValueError(f"ack must be 'vehicle' or 'planned', got {self.ack!r}")
        if self.fence not in ("pass", "obstacles"):
            raise ValueError(f"fence must be 'pass' or 'obstacles', got {self.fence!r}")
        if self.readback not in ("sparse", "dense"):
            raise ValueError(f"readback must be 'sparse' or 'dense', got {self.readback!r}")


@dataclass(kw_only=True)
class BrokeredMission:
    """One mission a GCS uploaded through the broker (what the REST side lists next to its own uploads).

    ``state``: ``planning``, ``uploading``, ``accepted``, ``rejected`` (by a check, the planner or the vehicle),
    ``failed`` (link or timeout), ``cancelled`` (by the GCS)."""

    id: int
    source: str
    sparse_items: tuple[MissionItem, ...]
    dense_items: tuple[MissionItem, ...] = ()
    state: str = "planning"
    result: int | None = None
    text: str = ""
    length_m: float = 0.0
    created_s: float = 0.0
    finished_s: float | None = None


class _Refused(Exception):  # noqa: N818 - an answer, not an error
    def __init__(self, result: int, text: str) -> None:
        super().__init__(text)
        self.result = result
        self.text = text


class MissionBroker:
    """Answer GCS mission uploads with planned dense missions; see the module docstring."""

    def __init__(
        self,
        *,
        scenario: Scenario,
        executor: Executor,
        link: VehicleLink,
        send: Callable[[bytes], None],
        options: BrokerOptions | None = None,
        on_mission: Callable[[BrokeredMission], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.options = options or BrokerOptions()
        self.scenario = scenario
        self._executor = executor
        self._link = link
        self._send = send
        self._on_mission = on_mission
        self._clock = clock
        self._checks: ItemChecks | None = None
        self._preparing: asyncio.Task[None] | None = None
        self.server = MissionServer(
            check_item=self._check_item,
            admit=self._admit,
            max_items=self.options.max_items,
            timings=self.options.timings,
        )
        self._decoder = dialect.MAVLink(None)
        self._as_autopilot = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
        self._as_service = dialect.MAVLink(None, srcSystem=1, srcComponent=self.options.service_component)
        self._pipeline: asyncio.Task[None] | None = None
        self._ticker: asyncio.Task[None] | None = None
        self._active: DenseMission | None = None
        self._next_heartbeat_s = 0.0
        self._ids = itertools.count(1)
        self.missions: list[BrokeredMission] = []

    # -- lifecycle ---------------------------------------------------------------------------------------------

    def start(self) -> None:
        """Start the ticker and build the scenario's world off the event loop (see :meth:`ready`)."""
        if self._ticker is None:
            self._ticker = asyncio.create_task(self._tick_loop())
            self._preparing = asyncio.create_task(self._prepare())

    async def _prepare(self) -> None:
        self._checks = await asyncio.to_thread(ItemChecks, self.scenario)

    async def ready(self) -> None:
        """Wait until the item checks exist (building the world can compile numba kernels on a fresh install: the
        loop keeps routing meanwhile; uploads are refused with "msf: planner starting")."""
        if self._preparing is not None:
            await self._preparing

    @property
    def checks(self) -> ItemChecks:
        if self._checks is None:
            raise RuntimeError("the broker is not ready: await ready() after start()")
        return self._checks

    def _check_item(self, item: MissionItem, count: int) -> Rejection | None:
        return self.checks(item, count)

    async def stop(self) -> None:
        for task in (self._ticker, self._pipeline, self._preparing):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        self._ticker = self._pipeline = self._preparing = None

    @property
    def vehicle_system(self) -> int | None:
        try:
            return self._link.peer.target_system
        except LinkError:
            return None

    @property
    def active(self) -> DenseMission | None:
        """The brokered dense mission the vehicle holds (progress is translated while it is set)."""
        return self._active

    def forget(self) -> None:
        """The vehicle's mission was replaced by someone else: stop serving and translating ours."""
        self._active = None
        self.server.set_mission(())

    # -- router hooks ------------------------------------------------------------------------------------------

    def wants(self, frame: Frame, _channel: str, role: Role) -> bool:
        """Divert predicate: mission-protocol frames a GCS addresses to the autopilot (mission type MISSION)."""
        if role is not Role.GCS or not frame.known:
            return False
        msgid = frame.msgid
        if msgid not in UPLOAD_IDS and msgid not in DOWNLOAD_IDS and msgid not in _SET_CURRENT_IDS:
            return False
        if msgid in (COMMAND_INT, COMMAND_LONG) and frame.field("command") != MAV_CMD_DO_SET_MISSION_CURRENT:
            return False
        system = self.vehicle_system
        target_system, target_component = frame.target
        if system is None or target_system != system or target_component not in (0, 1):
            return False
        if frame.field_or("mission_type") != 0:
            return False  # fence and rally pass through
        if msgid in UPLOAD_IDS:
            return True
        if msgid in _SET_CURRENT_IDS:
            return self._active is not None
        return self._active is not None or (self.server.busy and msgid == 47)

    def wants_progress(self, frame: Frame, _channel: str, role: Role) -> bool:
        """Divert predicate: the vehicle's progress reports, while a brokered mission is on it."""
        active = self._active
        if role is not Role.VEHICLE or active is None or frame.src_system != self.vehicle_system:
            return False
        if frame.msgid == MISSION_CURRENT:
            if frame.field("total") not in (len(active.items), 0xFFFF):
                _log.info("the vehicle's mission changed (total %d): progress passes unchanged", frame.field("total"))
                self.forget()
                return False
            return True
        return frame.msgid == MISSION_ITEM_REACHED

    def on_frame(self, raw: bytes) -> None:
        """A frame the router diverted to the broker."""
        for msg in self._decoder.parse_buffer(raw) or []:
            kind = msg.get_type()
            if kind == "MISSION_CURRENT":
                self._translate_current(msg)
            elif kind == "MISSION_ITEM_REACHED":
                self._translate_reached(msg)
            elif kind == "MISSION_SET_CURRENT":
                self._set_current(int(msg.seq))
            elif kind in ("COMMAND_LONG", "COMMAND_INT"):
                self._set_current_command(msg)
            else:
                self._emit(self.server.on_message(msg, self._clock()))
                self._serve_requests()

    # -- sending -----------------------------------------------------------------------------------------------

    def _emit(self, messages: list[Any]) -> None:
        system = self.vehicle_system or 1
        for msg in messages:
            mav = self._as_service if msg.get_type() in ("STATUSTEXT", "HEARTBEAT") else self._as_autopilot
            mav.srcSystem = system
            raw = bytes(msg.pack(mav))
            mav.seq = (mav.seq + 1) % 256
            self._send(raw)

    def statustext(self, text: str, severity: int = SEVERITY_INFO) -> None:
        self._emit(self.server.statustext(text, severity))

    async def _tick_loop(self) -> None:
        while True:
            await asyncio.sleep(self.options.tick_s)
            try:
                self._tick(self._clock())
            except Exception:  # a bug must not stop the broker's clock: log it (tests count ERROR records)
                _log.exception("broker tick failed")

    def _tick(self, now: float) -> None:
        self._emit(self.server.on_tick(now))
        self._serve_requests()
        if now >= self._next_heartbeat_s and self.vehicle_system is not None:
            self._next_heartbeat_s = now + 1.0
            heartbeat = dialect.MAVLink_heartbeat_message(
                MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, 4, 3
            )
            self._emit([heartbeat])

    # -- requests from the mission server ----------------------------------------------------------------------

    def _admit(self, partner: tuple[int, int], _count: int) -> Rejection | None:
        if self._checks is None:
            return Rejection(ERROR, "msf: planner starting")
        if not self._link.connected:
            return Rejection(ERROR, "msf: no vehicle link")
        if self._pipeline is not None and not self._pipeline.done():
            return Rejection(ERROR, "msf: busy (vehicle upload running)")
        if self._link.transfer_running:
            return Rejection(ERROR, "msf: busy (vehicle transfer running)")
        return None

    def _serve_requests(self) -> None:
        for request in self.server.take_requests():
            if isinstance(request, UploadReceived | ClearRequested):
                self._pipeline = asyncio.create_task(self._run(request))
            elif isinstance(request, UploadEnded) and request.reason == "ack_hold":
                if self._pipeline is not None:
                    self._pipeline.cancel()  # cancels the dense upload (OPERATION_CANCELLED to the vehicle)
                record = self._open_record(request.partner)
                stage = record.state if record is not None else "planning"
                text = "msf: planning took too long" if stage == "planning" else "msf: vehicle upload failed: timeout"
                self.statustext(text, SEVERITY_CRITICAL)
                self._finish_record(request.partner, "failed", ERROR, text)

    async def _run(self, request: UploadReceived | ClearRequested) -> None:
        try:
            await self._pipeline_of(request)
        except asyncio.CancelledError:
            raise
        except Exception:  # a bug answers the GCS instead of leaving it waiting for the hold limit
            _log.exception("mission pipeline failed")
            self._emit(self.server.finish(request.partner, ERROR, self._clock(), "msf: internal error", SEVERITY_ERROR))

    async def _pipeline_of(self, request: UploadReceived | ClearRequested) -> None:
        partner = request.partner
        if isinstance(request, ClearRequested) or not request.items:
            await self._clear(partner)
            return
        record = BrokeredMission(
            id=next(self._ids),
            source=f"gcs:{partner[0]}/{partner[1]}",
            sparse_items=request.items,
            created_s=self._clock(),
        )
        self.missions.append(record)
        self._notify(record)
        try:
            dense = await self._plan(request.items, record)
        except _Refused as refused:
            self._finish(partner, refused.result, refused.text, SEVERITY_ERROR, record, "rejected")
            return
        record.dense_items, record.state = dense.items, "uploading"
        self._notify(record)
        summary = f"msf: {len(request.items)} wp -> {len(dense.items)} items, {record.length_m:.1f} m"
        if self.options.ack == "planned":
            self._emit(self.server.finish(partner, ACCEPTED, self._clock(), f"msf: planned {summary[5:]}"))
        result, text, severity = await self._upload(dense)
        if result == ACCEPTED:
            self._active = dense
            self.server.set_mission(request.items if self.options.readback == "sparse" else dense.items)
        state = "accepted" if result == ACCEPTED else ("rejected" if result != ERROR else "failed")
        self._finish(partner, result, summary if result == ACCEPTED else text, severity, record, state)

    async def _plan(self, items: tuple[MissionItem, ...], record: BrokeredMission) -> DenseMission:
        scenario, checker, fence = self.scenario, self.checks.checker, None
        if self.options.fence == "obstacles":
            scenario, checker, fence = await self._fenced(items)
        launch = self._launch_enu_m()
        legs = legs_of(items, scenario.home, launch)
        plans = await plan_legs(scenario, legs, self._executor, self.options.planner, self.options.quantisation_m)
        for leg, result in zip(legs, plans, strict=True):
            if result.status != PlanStatus.EXACT.value:
                origin = "launch" if leg.from_seq < 0 else f"wp{leg.from_seq}"
                raise _Refused(INVALID, f"msf: no path {origin}->wp{leg.to_seq}")
        paths = [p.path_enu_m for p in plans]
        radius = max(scenario.vehicle.safety_margin_m, 0.1)
        rounder = clearance_rounder(checker, scenario.home)
        dense = build_dense(items, legs, paths, scenario.home, radius, rounder)
        problem = verify_dense(dense, scenario, checker, launch)
        if problem is None and fence is not None:
            problem = _leaves_inclusion(dense, scenario, launch, fence)
        if problem is not None:
            raise _Refused(INVALID, problem)
        record.length_m = float(sum(p.length_m for p in plans))
        return dense

    async def _fenced(self, items: tuple[MissionItem, ...]) -> tuple[Scenario, CollisionChecker, Fence]:
        """The scenario with the vehicle's exclusion zones as obstacles, its checker and the fence; refuses a
        waypoint that the fence forbids, or a fence that cannot be read."""
        try:
            fence_items = await self._link.download_mission(mission_type=MissionType.FENCE)
        except (MissionError, LinkError) as error:
            raise _Refused(ERROR, f"msf: cannot read the vehicle's fence: {error}"[:150]) from error
        fence = fence_of_items(fence_items, self.scenario)
        for item in items:
            zone = zone_of_waypoint(item, self.scenario, fence)
            if zone is not None:
                raise _Refused(INVALID, f"msf: wp {item.seq} breaks {zone}")
        if not any(not zone.inclusion for zone in fence.zones):
            return self.scenario, self.checks.checker, fence
        scenario = with_exclusions(self.scenario, fence)
        checker = await asyncio.to_thread(lambda: CollisionChecker(build_world(scenario)))
        return scenario, checker, fence

    def _launch_enu_m(self) -> tuple[float, float, float]:
        """Where the vehicle takes off: below the scenario's start (the simulator spawns there)."""
        start = self.scenario.start_enu_m
        return (float(start[0]), float(start[1]), 0.0)

    async def _upload(self, dense: DenseMission) -> tuple[int, str, int]:
        try:
            await self._link.upload_mission(dense.items)
        except MissionRejected as error:
            if error.result == NO_SPACE:
                return error.result, f"msf: {len(dense.items)} dense items > vehicle", SEVERITY_ERROR
            return error.result, f"msf: vehicle refused: {error.result_name}", SEVERITY_ERROR
        except MissionTimeout:
            return ERROR, "msf: vehicle upload failed: timeout", SEVERITY_CRITICAL
        except (MissionError, LinkError) as error:
            return ERROR, f"msf: vehicle upload failed: {error}"[:150], SEVERITY_CRITICAL
        return ACCEPTED, "", SEVERITY_INFO

    async def _clear(self, partner: tuple[int, int]) -> None:
        try:
            await self._link.clear_mission()
        except MissionRejected as error:
            self._emit(
                self.server.finish(
                    partner, error.result, self._clock(), "msf: vehicle refused the clear", SEVERITY_ERROR
                )
            )
            return
        except (MissionError, LinkError):
            self._emit(self.server.finish(partner, ERROR, self._clock(), "msf: no vehicle link", SEVERITY_ERROR))
            return
        self.forget()
        self._emit(self.server.finish(partner, ACCEPTED, self._clock()))

    def _finish(
        self, partner: tuple[int, int], result: int, text: str, severity: int, record: BrokeredMission, state: str
    ) -> None:
        if self.options.ack == "planned" and record.state == "uploading":
            self.statustext(
                text if result != ACCEPTED else f"msf: vehicle has {len(record.dense_items)} items", severity
            )
        else:
            self._emit(self.server.finish(partner, result, self._clock(), text, severity))
        record.state, record.result, record.text, record.finished_s = state, result, text, self._clock()
        self._notify(record)

    def _open_record(self, partner: tuple[int, int]) -> BrokeredMission | None:
        for record in reversed(self.missions):
            if record.source == f"gcs:{partner[0]}/{partner[1]}" and record.finished_s is None:
                return record
        return None

    def _finish_record(self, partner: tuple[int, int], state: str, result: int, text: str) -> None:
        record = self._open_record(partner)
        if record is not None:
            record.state, record.result, record.text, record.finished_s = state, result, text, self._clock()
            self._notify(record)

    def _notify(self, record: BrokeredMission) -> None:
        if self._on_mission is not None:
            try:
                self._on_mission(record)
            except Exception:
                _log.exception("mission listener failed")

    # -- progress ----------------------------------------------------------------------------------------------

    def _translate_current(self, msg: Any) -> None:
        active = self._active
        if active is None:
            return
        seq = min(max(int(msg.seq), 0), len(active.sparse_of_dense) - 1)
        sparse = active.sparse_of_dense[seq]
        translated = dialect.MAVLink_mission_current_message(
            sparse, active.sparse_count, int(getattr(msg, "mission_state", 0)), int(getattr(msg, "mission_mode", 0))
        )
        self._emit([translated])

    def _translate_reached(self, msg: Any) -> None:
        active = self._active
        sparse = active.reached(int(msg.seq)) if active is not None else None
        if sparse is not None:
            self._emit([dialect.MAVLink_mission_item_reached_message(sparse)])

    def _set_current(self, sparse_seq: int) -> bool:
        """MISSION_SET_CURRENT to the vehicle at the first dense item of the leg to ``sparse_seq``."""
        active = self._active
        system = self.vehicle_system
        if active is None or system is None or not 0 <= sparse_seq < active.sparse_count:
            return False
        self._link.send(dialect.MAVLink_mission_set_current_message(system, 1, active.first_dense(sparse_seq)))
        return True

    def _set_current_command(self, msg: Any) -> None:
        """MAV_CMD_DO_SET_MISSION_CURRENT (param1 = sparse seq): sent on as MISSION_SET_CURRENT (PX4 treats both
        alike); the GCS's COMMAND_ACK comes from us as the autopilot, since the vehicle answers the link."""
        seq = msg.param1
        valid = seq == seq and float(seq).is_integer() and self._set_current(int(seq))
        result = 0 if valid else 2  # MAV_RESULT ACCEPTED / DENIED
        ack = dialect.MAVLink_command_ack_message(
            MAV_CMD_DO_SET_MISSION_CURRENT, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        self._emit([ack])


def _leaves_inclusion(
    dense: DenseMission, scenario: Scenario, launch_enu_m: tuple[float, float, float], fence: Fence
) -> str | None:
    """The STATUSTEXT for the first leg of the dense mission (as stored) that leaves an inclusion zone, or None."""
    chains, _ = flight_segments(dense.items, scenario.home, launch_enu_m)
    for chain in chains:
        found = outside_inclusion(np.array([point for _, point in chain], dtype=float), fence)
        if found is not None:
            label, index = found
            return f"msf: leg to wp {dense.sparse_of_dense[chain[index][0]]} leaves {label}"
    return None
