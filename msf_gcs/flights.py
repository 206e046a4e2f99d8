"""Mission uploads and flights run by the service (background tasks, one per vehicle at a time).

A flight in ``mission`` mode: upload the plan's mission (lossy-proof ``VehicleLink.upload_mission``, with NAV_LAND at
the end), arm, switch to MISSION, follow the vehicle until it has reached the last item and disarmed. A flight in
``offboard-apf`` mode: ``msf-gcs fly``'s ground loop (take-off, OFFBOARD, the APF avoider against the ADS-B tracks,
land at the goal) in a thread of its own over the same ``VehicleLink`` (``msf_gcs.offboard_flights``). States:
created -> uploading (mission mode only) -> arming -> airborne -> landing -> landed, or aborted (``abort``: Hold,
then RTL), preempted (someone else changed the mode), failed (the link or the vehicle refused, or an offboard
flight did not land within 1 m of the goal). Telemetry is recorded at ``settings.telemetry_hz`` as ENU metres about
the plan's home, with the moving obstacles as the ground sees them (ADS-B).
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

from msf_gcs.flight import FlightEvent
from msf_gcs.mission_json import mission_document
from msf_gcs.offboard_flights import OffboardDone, OffboardRun, OffboardStatus, state_of_outcome, state_of_phase
from msf_gcs.store.ids import new_id, utc_now
from msf_gcs.vehicles import Vehicle
from vehicle_link import (
    LinkError,
    MissionOptions,
    MissionRejected,
    MissionTimeout,
    Plan,
    TransferStats,
    geodetic_to_enu,
    plan_from_dict,
    plan_to_mission,
)
from vehicle_link.errors import CommandError

__all__ = ["ENDED", "FLIGHT_STATES", "FlightManager", "LiveFlight", "LiveMission"]

_log = logging.getLogger(__name__)

FLIGHT_STATES = ("created", "uploading", "arming", "airborne", "landing", "landed", "aborted", "preempted", "failed")
ENDED = frozenset({"landed", "aborted", "preempted", "failed"})
_DISARM_WAIT_S = 15.0  # PX4's COM_DISARM_LAND is 2 s by default
_MISSION_MODES = frozenset({"MISSION", "LAND", "TAKEOFF", "READY", "UNKNOWN"})


@dataclass
class LiveMission:
    id: str
    vehicle_sysid: int
    plan_id: str | None
    total: int
    state: str = "queued"
    stats: TransferStats | None = None
    problem: dict[str, Any] | None = None

    def progress(self) -> dict[str, Any]:
        s = self.stats
        return {"total": self.total, "sent": s.done if s else 0, "resends": s.resends if s else 0}


@dataclass
class LiveFlight:
    id: str
    vehicle: Vehicle
    plan: Plan
    plan_id: str
    mode: str
    plan_doc: dict[str, Any] = field(default_factory=dict)
    state: str = "created"
    started_s: float = field(default_factory=time.monotonic)
    track: list[dict[str, Any]] = field(default_factory=list)
    track_changed: asyncio.Event = field(default_factory=asyncio.Event)
    summary: dict[str, Any] = field(default_factory=dict)
    task: asyncio.Task[None] | None = None

    def enu(self) -> dict[str, Any] | None:
        """The vehicle's position now, ENU metres about the plan's home (z = relative altitude), or None."""
        snap = self.vehicle.link.telemetry
        if not (math.isfinite(snap.lat_deg) and math.isfinite(snap.lon_deg) and math.isfinite(snap.alt_rel_m)):
            return None
        home = self.plan.home
        east, north, _ = geodetic_to_enu(snap.lat_deg, snap.lon_deg, home.alt_amsl_m, home)
        vn, ve, vd = snap.vel_ned_mps
        return {
            "t_ms": int((time.monotonic() - self.started_s) * 1000),
            "x_m": east,
            "y_m": north,
            "z_m": snap.alt_rel_m,
            "vx_mps": ve if math.isfinite(ve) else 0.0,
            "vy_mps": vn if math.isfinite(vn) else 0.0,
            "vz_mps": -vd if math.isfinite(vd) else 0.0,
            "yaw_deg": math.degrees(snap.yaw_rad) if math.isfinite(snap.yaw_rad) else 0.0,
            "mode": snap.mode,
            "armed": snap.armed,
            "movers": self.movers(),
        }

    def movers(self) -> dict[str, list[float]]:
        """The moving obstacles as the ground sees them: each live ADS-B track's last reported position (ENU metres
        about the plan's home, z up from the home's altitude), by callsign."""
        link = self.vehicle.link
        seen: dict[str, list[float]] = {}
        for track in link.traffic.tracks(time.monotonic()):
            if math.isfinite(track.lat_deg) and math.isfinite(track.alt_amsl_m):
                seen[track.callsign] = [round(v, 3) for v in track.pos_enu_m(self.plan.home)]
        return seen


def _stats_json(stats: TransferStats | None) -> dict[str, Any]:
    if stats is None:
        return {}
    return {
        "total": stats.total,
        "done": stats.done,
        "messages_sent": stats.messages_sent,
        "resends": stats.resends,
        "duplicates_received": stats.duplicates_received,
        "duration_s": stats.duration_s,
    }


def _failure(error: BaseException) -> dict[str, Any]:
    if isinstance(error, MissionRejected):
        return {"type": "/problems/mission-rejected", "detail": str(error), "mav_result": error.result}
    if isinstance(error, MissionTimeout):
        return {"type": "/problems/vehicle-timeout", "detail": str(error)}
    if isinstance(error, CommandError):
        return {"type": "/problems/command-failed", "detail": str(error), "mav_result": error.result}
    return {"type": "/problems/link-error", "detail": str(error)}


class FlightManager:
    """Owns the background tasks; the routers call :meth:`upload`, :meth:`fly` and :meth:`abort`."""

    def __init__(self, services: Any) -> None:
        self._services = services
        self.missions: dict[str, LiveMission] = {}
        self.flights: dict[str, LiveFlight] = {}
        self._tasks: set[asyncio.Task[Any]] = set()

    def _spawn(self, coroutine: Any) -> asyncio.Task[Any]:
        task = asyncio.get_running_loop().create_task(coroutine)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return task

    # -- mission uploads ---------------------------------------------------------------------------------------

    async def _new_mission(self, vehicle: Vehicle, plan_id: str | None, items: list[Any]) -> LiveMission:
        assert vehicle.sysid is not None
        live = LiveMission(id=new_id(), vehicle_sysid=vehicle.sysid, plan_id=plan_id, total=len(items))
        row = {
            "id": live.id,
            "vehicle_sysid": vehicle.sysid,
            "plan_id": plan_id,
            "state": live.state,
            "items": json.dumps(mission_document(items), allow_nan=False),
            "stats": "{}",
            "created_at": utc_now(),
        }
        await asyncio.to_thread(self._services.store.put_mission, row)
        self.missions[live.id] = live
        return live

    async def _upload(self, vehicle: Vehicle, live: LiveMission, items: list[Any], flight_id: str | None) -> None:
        """Upload and persist the outcome; raises the link's error after recording it."""
        events, store = self._services.events, self._services.store
        shown = [0]

        def progress(stats: TransferStats) -> None:
            live.stats = stats
            if stats.done - shown[0] >= 10 or stats.finished_s is not None:
                shown[0] = stats.done
                events.publish_soon(
                    "mission.progress",
                    {"mission_id": live.id, **live.progress()},
                    vehicle_sysid=live.vehicle_sysid,
                    flight_id=flight_id,
                )

        live.state = "uploading"
        await asyncio.to_thread(store.update_mission, live.id, state="uploading")
        try:
            live.stats = await vehicle.link.upload_mission(items, progress=progress)
            live.state = "succeeded"
        except LinkError as error:
            live.state, live.problem = "failed", _failure(error)
            raise
        finally:
            await asyncio.to_thread(
                store.update_mission,
                live.id,
                state=live.state,
                stats=json.dumps(_stats_json(live.stats)),
                problem=None if live.problem is None else json.dumps(live.problem),
                finished_at=utc_now(),
            )
            await events.publish(
                "mission.finished",
                {"mission_id": live.id, "state": live.state, **live.progress()},
                vehicle_sysid=live.vehicle_sysid,
                flight_id=flight_id,
            )

    async def upload(self, vehicle: Vehicle, plan_id: str, plan_doc: dict[str, Any]) -> LiveMission:
        items = plan_to_mission(plan_from_dict(plan_doc), MissionOptions())
        live = await self._new_mission(vehicle, plan_id, items)
        vehicle.busy_with = f"mission:{live.id}"

        async def run() -> None:
            try:
                await self._upload(vehicle, live, items, None)
            except LinkError:
                pass
            finally:
                vehicle.busy_with = None

        self._spawn(run())
        return live

    # -- flights -----------------------------------------------------------------------------------------------

    async def fly(self, vehicle: Vehicle, plan_id: str, plan_doc: dict[str, Any], mode: str) -> LiveFlight:
        assert vehicle.sysid is not None
        plan = plan_from_dict(plan_doc)
        flight = LiveFlight(id=new_id(), vehicle=vehicle, plan=plan, plan_id=plan_id, mode=mode, plan_doc=plan_doc)
        row = {
            "id": flight.id,
            "vehicle_sysid": vehicle.sysid,
            "plan_id": plan_id,
            "mission_id": None,
            "mode": mode,
            "state": flight.state,
            "summary": "{}",
            "created_at": utc_now(),
        }
        await asyncio.to_thread(self._services.store.put_flight, row)
        self.flights[flight.id] = flight
        vehicle.busy_with = f"flight:{flight.id}"
        flight.task = self._spawn(self._run_flight(flight))
        return flight

    async def _state(self, flight: LiveFlight, state: str, **values: Any) -> None:
        flight.state = state
        update: dict[str, Any] = {"state": state, **values}
        if state in ENDED:
            flight.vehicle.busy_with = None
            update["ended_at"] = utc_now()
            update["summary"] = json.dumps(flight.summary, allow_nan=False)
        await asyncio.to_thread(self._services.store.update_flight, flight.id, **update)
        await self._services.events.publish(
            "flight.state",
            {"flight_id": flight.id, "state": state},
            vehicle_sysid=flight.vehicle.sysid,
            flight_id=flight.id,
        )

    async def _run_flight(self, flight: LiveFlight) -> None:
        recorder = self._spawn(self._record(flight))
        try:
            await (self._fly_offboard(flight) if flight.mode == "offboard-apf" else self._fly(flight))
        except asyncio.CancelledError:
            raise
        except LinkError as error:
            flight.summary["problem"] = _failure(error)
            await self._state(flight, "failed")
        finally:
            await asyncio.sleep(0.5)  # a last few track points on the ground
            recorder.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await recorder

    async def _fly(self, flight: LiveFlight) -> None:
        link = flight.vehicle.link
        items = plan_to_mission(flight.plan, MissionOptions(land_at_end=True))
        last = len(items) - 1
        live = await self._new_mission(flight.vehicle, flight.plan_id, items)
        await self._state(flight, "uploading", mission_id=live.id)
        await self._upload(flight.vehicle, live, items, flight.id)
        flight.summary["mission"] = {"mission_id": live.id, **_stats_json(live.stats)}
        await self._state(flight, "arming")
        await link.arm()
        await link.set_px4_mode("MISSION")
        await self._state(flight, "airborne")
        armed_seen = mission_seen = False  # the telemetry may still show the state before our commands
        while True:
            snap = link.telemetry
            armed_seen = armed_seen or snap.armed
            mission_seen = mission_seen or snap.mode == "MISSION"
            if flight.state == "airborne" and (snap.mission_seq == last or snap.last_reached_seq >= last):
                await self._state(flight, "landing")
            if armed_seen and not snap.armed and snap.last_reached_seq >= last:
                self._summarise(flight, "mission complete")
                await self._state(flight, "landed")
                return
            if mission_seen and snap.armed and snap.mode not in _MISSION_MODES and snap.last_reached_seq < last:
                self._summarise(flight, f"mode changed to {snap.mode}")
                await self._state(flight, "preempted")
                return
            if armed_seen and not snap.armed and snap.last_reached_seq < last:
                self._summarise(flight, f"disarmed after item {snap.last_reached_seq} of {last}")
                await self._state(flight, "failed")
                return
            await asyncio.sleep(0.05)

    async def _fly_offboard(self, flight: LiveFlight) -> None:
        """Run an :class:`OffboardRun` and turn what it posts into states, events and the summary."""
        inbox: asyncio.Queue[Any] = asyncio.Queue()
        run = OffboardRun(flight.vehicle.link, flight.plan_doc, inbox.put_nowait, name=f"flight-{flight.id}")
        run.start()
        try:
            while not isinstance(item := await inbox.get(), OffboardDone):
                await self._offboard_item(flight, item)
        except asyncio.CancelledError:  # abort: streaming stops and Hold is commanded before this task ends
            await asyncio.shield(run.stop())
            while not inbox.empty():
                if isinstance(item := inbox.get_nowait(), OffboardDone) and item.summary is not None:
                    flight.summary.update(item.summary)
            raise
        if item.summary is not None:
            flight.summary.update(item.summary)
        state = state_of_outcome(item.code)
        if state == "landed":  # on the ground: wait for the vehicle's auto-disarm, as a mission flight does
            deadline = time.monotonic() + _DISARM_WAIT_S
            while flight.vehicle.link.telemetry.armed and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            flight.summary["disarmed"] = not flight.vehicle.link.telemetry.armed
        else:
            flight.summary["problem"] = {"type": "/problems/flight-failed", "detail": item.reason, "code": item.code}
        self._summarise(flight, item.reason)
        await self._state(flight, state)

    async def _offboard_item(self, flight: LiveFlight, item: Any) -> None:
        if isinstance(item, OffboardStatus):
            flight.summary["progress"] = item.status
            return
        if not isinstance(item, FlightEvent):
            return
        if item.kind == "phase" and (state := state_of_phase(flight.state, item.detail)) is not None:
            await self._state(flight, state)
        await self._services.events.publish(
            "flight.event",
            {"flight_id": flight.id, "t_s": round(item.t_s, 3), "kind": item.kind, "detail": item.detail},
            vehicle_sysid=flight.vehicle.sysid,
            flight_id=flight.id,
        )

    def _summarise(self, flight: LiveFlight, reason: str) -> None:
        points = flight.track
        flown = sum(
            math.dist((a["x_m"], a["y_m"], a["z_m"]), (b["x_m"], b["y_m"], b["z_m"]))
            for a, b in itertools.pairwise(points)
        )
        flight.summary.update(
            reason=reason,
            duration_s=round(time.monotonic() - flight.started_s, 3),
            track_points=len(points),
            flown_m=round(flown, 3),
            max_alt_m=round(max((p["z_m"] for p in points), default=0.0), 3),
        )

    async def _record(self, flight: LiveFlight) -> None:
        """Sample the vehicle at ``telemetry_hz``; commit a batch every second."""
        period_s = 1.0 / self._services.settings.telemetry_hz
        pending: list[dict[str, Any]] = []
        flushed_s = time.monotonic()
        store = self._services.store
        try:
            while True:
                point = flight.enu()
                if point is not None and (not flight.track or point["t_ms"] > flight.track[-1]["t_ms"]):
                    flight.track.append(point)
                    pending.append({"flight_id": flight.id, **point, "movers": json.dumps(point["movers"])})
                    flight.track_changed.set()
                    flight.track_changed = asyncio.Event()
                if pending and time.monotonic() - flushed_s >= 1.0:
                    batch, pending = pending, []
                    await asyncio.to_thread(store.add_telemetry, batch)
                    flushed_s = time.monotonic()
                await asyncio.sleep(period_s)
        finally:
            if pending:
                await asyncio.to_thread(store.add_telemetry, pending)

    async def abort(self, flight: LiveFlight) -> None:
        """Stop following the flight, then command Hold and RTL. An offboard flight is put in Hold first, while
        its setpoints still flow: the vehicle is never left in OFFBOARD without a stream."""
        link = flight.vehicle.link
        if flight.mode == "offboard-apf":
            with contextlib.suppress(LinkError):
                await link.set_px4_mode("HOLD")
        if flight.task is not None:
            flight.task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await flight.task
        try:
            await link.set_px4_mode("HOLD")
            await link.set_px4_mode("RTL")
            flight.summary["abort"] = "hold, then rtl: accepted"
        except LinkError as error:
            flight.summary["abort"] = f"failed: {error}"
        self._summarise(flight, "aborted")
        await self._state(flight, "aborted")

    async def close(self) -> None:
        for task in list(self._tasks):
            task.cancel()
        for task in list(self._tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
