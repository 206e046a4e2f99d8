"""The async facade: one :class:`VehicleLink` owns a transport, the reader and ticker tasks and the protocols.

    async with VehicleLink(MavutilTransport("udpin:0.0.0.0:14550")) as link:
        await link.wait_vehicle(timeout_s=10)
        stats = await link.upload_mission(items)
        items_back = await link.download_mission()

Every protocol is a sans-I/O state machine (``start``/``on_message``/``on_tick``/``outcome``); the facade feeds
them received messages and the monotonic clock and sends what they return. Only messages from the connected
vehicle, of the types in :data:`ALLOWED_TYPES`, reach the state machines (ADSB_VEHICLE is accepted from any
system: a receiver may be a separate component or system). One mission transfer runs at a time.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from vehicle_link.clock import ControlClock
from vehicle_link.command import (
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_SET_MODE,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    PX4_MODES,
    Command,
    CommandOutcome,
    CommandTimings,
)
from vehicle_link.errors import LinkError, LinkLost, VehicleNotFound
from vehicle_link.heartbeat import Heartbeat, HeartbeatTimings, VehicleHeartbeat, is_autopilot_heartbeat
from vehicle_link.mission_clear import MissionClear
from vehicle_link.mission_download import MissionDownload
from vehicle_link.mission_item import MissionItem, MissionType
from vehicle_link.mission_upload import MissionUpload
from vehicle_link.offboard import OffboardStreamer, Setpoint
from vehicle_link.telemetry import TELEMETRY_TYPES, Telemetry, TelemetrySnapshot
from vehicle_link.traffic import Traffic
from vehicle_link.transfer import Peer, TransferStats, TransferTimings
from vehicle_link.transport import Transport, TransportClosed

__all__ = ["ALLOWED_TYPES", "LinkConfig", "VehicleLink"]

_log = logging.getLogger(__name__)

ALLOWED_TYPES = TELEMETRY_TYPES | {
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
    "MISSION_ACK",
    "COMMAND_ACK",
    "ADSB_VEHICLE",
    "POSITION_TARGET_LOCAL_NED",
}

Progress = Callable[[TransferStats], None]


@dataclass(frozen=True, kw_only=True)
class LinkConfig:
    """Our MAVLink ids and protocol timings.

    Default 246/195 (``MAV_COMP_ID_PATHPLANNER``): never 255/190 (QGroundControl's, which MAVSDK ignores) nor
    245/190 (MAVSDK's own ground-station default), so a GCS routed through the service never shares our address.

    ``download_window``: requests outstanding at once on download (1 = stop-and-wait)."""

    system_id: int = 246
    component_id: int = 195
    tick_s: float = 0.01
    download_window: int = 4
    transfer: TransferTimings = field(default_factory=TransferTimings)
    command: CommandTimings = field(default_factory=CommandTimings)
    heartbeat: HeartbeatTimings = field(default_factory=HeartbeatTimings)

    def __post_init__(self) -> None:
        Peer(own_system=self.system_id, own_component=self.component_id)  # validates the ids
        if not (math.isfinite(self.tick_s) and 0 < self.tick_s <= 0.1):
            raise ValueError(f"tick_s must be in (0, 0.1] s, got {self.tick_s}")
        if not 1 <= self.download_window <= 64:
            raise ValueError(f"download_window must be in [1, 64], got {self.download_window}")


class _Machine(Protocol):
    def on_message(self, msg: Any, now_s: float) -> list[Any]: ...

    def on_tick(self, now_s: float) -> list[Any]: ...

    @property
    def outcome(self) -> Any: ...


@dataclass
class _Active:
    machine: _Machine
    done: asyncio.Event
    progress: Progress | None = None
    stats: TransferStats | None = None
    failure: BaseException | None = None


class VehicleLink:
    """The ground link to one vehicle over ``transport`` (which it owns and closes)."""

    def __init__(
        self, transport: Transport, config: LinkConfig | None = None, *, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self._transport = transport
        self.config = config or LinkConfig()
        self._clock = clock
        self._heartbeat = Heartbeat(timings=self.config.heartbeat)
        self._telemetry = Telemetry()
        self.traffic = Traffic()
        self.clock = ControlClock()  # the vehicle's time_boot_ms, for loops that tick on the vehicle's clock
        self._active: list[_Active] = []
        self._tasks: list[asyncio.Task[None]] = []
        self._mission_lock = asyncio.Lock()
        self._vehicle_seen = asyncio.Event()
        self._peer: Peer | None = None
        self._closed = False
        self.last_stats: TransferStats | None = None
        self._offboard: _Active | None = None
        self._was_connected = False
        self._listeners: list[Callable[[Any], None]] = []

    async def __aenter__(self) -> VehicleLink:
        self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    def start(self) -> None:
        """Start sending heartbeats and reading; called by ``async with``."""
        if self._tasks:
            return
        self._send_all(self._heartbeat.start(self._clock()))
        self._tasks = [asyncio.create_task(self._reader()), asyncio.create_task(self._ticker())]

    async def close(self) -> None:
        """Stop the tasks and close the transport."""
        if self._closed:
            return
        self._closed = True
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._transport.close()

    # -- vehicle -----------------------------------------------------------------------------------------------

    async def wait_vehicle(self, timeout_s: float = 10.0) -> VehicleHeartbeat:
        """Wait for an autopilot's HEARTBEAT; it becomes the target of every later call."""
        try:
            await asyncio.wait_for(self._vehicle_seen.wait(), timeout_s)
        except TimeoutError:
            raise VehicleNotFound(timeout_s) from None
        assert self._heartbeat.last is not None  # set together with the event
        return self._heartbeat.last

    @property
    def peer(self) -> Peer:
        if self._peer is None:
            raise LinkError("no vehicle yet: call wait_vehicle() first")
        return self._peer

    @property
    def connected(self) -> bool:
        """True while the vehicle's HEARTBEAT is younger than ``config.heartbeat.lost_after_s``."""
        return self._heartbeat.connected(self._clock())

    @property
    def transfer_running(self) -> bool:
        """True while a mission transfer (upload, download or clear) holds the link."""
        return self._mission_lock.locked()

    @property
    def telemetry(self) -> TelemetrySnapshot:
        return self._telemetry.snapshot

    # -- missions ----------------------------------------------------------------------------------------------

    async def upload_mission(
        self,
        items: Sequence[MissionItem],
        *,
        mission_type: int = MissionType.MISSION,
        timings: TransferTimings | None = None,
        progress: Progress | None = None,
    ) -> TransferStats:
        """Upload ``items``; raises a :class:`~vehicle_link.errors.MissionError` subclass on failure."""
        machine = MissionUpload(
            items, peer=self.peer, mission_type=mission_type, timings=timings or self.config.transfer
        )
        await self._run_transfer(machine, progress)
        return machine.stats

    async def download_mission(
        self,
        *,
        mission_type: int = MissionType.MISSION,
        timings: TransferTimings | None = None,
        progress: Progress | None = None,
    ) -> list[MissionItem]:
        """Download the vehicle's plan of ``mission_type`` (every item once and in order)."""
        machine = MissionDownload(
            peer=self.peer,
            mission_type=mission_type,
            timings=timings or self.config.transfer,
            window=self.config.download_window,
        )
        outcome = await self._run_transfer(machine, progress)
        return list(outcome.items)

    async def clear_mission(
        self, *, mission_type: int = MissionType.MISSION, timings: TransferTimings | None = None
    ) -> None:
        """Clear the vehicle's plan of ``mission_type``."""
        machine = MissionClear(peer=self.peer, mission_type=mission_type, timings=timings or self.config.transfer)
        await self._run_transfer(machine, None)

    async def _run_transfer(
        self, machine: MissionUpload | MissionDownload | MissionClear, progress: Progress | None
    ) -> Any:
        async with self._mission_lock:
            self.last_stats = machine.stats
            outcome = await self._run(machine, machine.start, progress, machine.stats)
            if outcome.error is not None:
                raise outcome.error
            return outcome

    # -- commands ----------------------------------------------------------------------------------------------

    async def command(
        self, command: int, params: Sequence[float] = (), *, as_int: bool = False, frame: int = 0
    ) -> CommandOutcome:
        """Send a command until its final COMMAND_ACK; raises CommandError / CommandTimeout on failure.

        Raises :class:`LinkLost` at once when the vehicle's heartbeat is missing."""
        self._require_connected()
        machine = Command(command, params, peer=self.peer, timings=self.config.command, as_int=as_int, frame=frame)
        outcome: CommandOutcome = await self._run(machine, machine.start, None, None)
        if outcome.error is not None:
            raise outcome.error
        return outcome

    async def arm(self, *, force: bool = False) -> CommandOutcome:
        """MAV_CMD_COMPONENT_ARM_DISARM (400) arm; ``force`` sends the magic 21196 in param2."""
        return await self.command(MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 21196.0 if force else 0.0))

    async def disarm(self) -> CommandOutcome:
        return await self.command(MAV_CMD_COMPONENT_ARM_DISARM, (0.0, 0.0))

    async def set_px4_mode(self, mode: str) -> CommandOutcome:
        """MAV_CMD_DO_SET_MODE (176) to a PX4 mode by name (``HOLD``, ``MISSION``, ``OFFBOARD``, ``RTL``, ...)."""
        try:
            main, sub = PX4_MODES[mode.upper()]
        except KeyError:
            raise ValueError(f"mode must be one of {sorted(PX4_MODES)}, got {mode!r}") from None
        return await self.command(MAV_CMD_DO_SET_MODE, (1.0, float(main), float(sub)))

    async def takeoff(self, *, alt_amsl_m: float = math.nan) -> CommandOutcome:
        """MAV_CMD_NAV_TAKEOFF (22): NaN altitude = the vehicle's MIS_TAKEOFF_ALT (param7 is AMSL)."""
        return await self.command(MAV_CMD_NAV_TAKEOFF, (math.nan,) * 6 + (alt_amsl_m,))

    async def land(self) -> CommandOutcome:
        return await self.command(MAV_CMD_NAV_LAND, (math.nan,) * 7)

    async def set_message_interval(self, message_id: int, interval_s: float) -> CommandOutcome:
        """MAV_CMD_SET_MESSAGE_INTERVAL (511); ``interval_s`` -1 stops the stream, 0 restores the default."""
        interval_us = interval_s if interval_s in (-1.0, 0.0) else interval_s * 1e6
        return await self.command(MAV_CMD_SET_MESSAGE_INTERVAL, (float(message_id), interval_us))

    # -- offboard ----------------------------------------------------------------------------------------------

    def start_offboard(self, setpoint: Setpoint, *, rate_hz: float = 20.0) -> OffboardStreamer:
        """Start streaming ``setpoint`` at ``rate_hz`` (then switch the vehicle to OFFBOARD by a mode command)."""
        self._require_connected()
        if self._offboard is not None:
            raise LinkError("offboard streaming already running")
        streamer = OffboardStreamer(peer=self.peer, rate_hz=rate_hz)
        streamer.set_setpoint(setpoint, self._clock())
        self._send_all(streamer.start(self._clock()))
        self._offboard = _Active(machine=streamer, done=asyncio.Event())
        self._active.append(self._offboard)
        return streamer

    def set_setpoint(self, setpoint: Setpoint) -> None:
        """Replace the streamed setpoint (sent at once when it changed)."""
        if self._offboard is None:
            raise LinkError("offboard streaming is not running: call start_offboard() first")
        streamer = self._offboard.machine
        assert isinstance(streamer, OffboardStreamer)
        self._send_all(streamer.set_setpoint(setpoint, self._clock()))

    def stop_offboard(self) -> None:
        """Stop streaming (PX4 fails safe after COM_OF_LOSS_T unless the mode changes first)."""
        if self._offboard is not None:
            streamer = self._offboard.machine
            assert isinstance(streamer, OffboardStreamer)
            streamer.stop()
            self._active.remove(self._offboard)
            self._offboard = None

    def _require_connected(self) -> None:
        now = self._clock()
        _ = self.peer
        if not self._heartbeat.connected(now):
            raise LinkLost(self._heartbeat.silence_s(now))

    def send(self, msg: Any) -> None:
        """Send one message as is (for streamers built on top of the link)."""
        self._send_all([msg])

    def add_listener(self, callback: Callable[[Any], None]) -> Callable[[], None]:
        """Call ``callback(msg)`` for every message the link accepts (its vehicle's, and ADS-B from anyone), from
        the reader task, before the link's own machines see it; returns the function that removes it.

        The seam for a loop that runs its own sans-I/O machine over this link (the service's offboard flights): it
        hears what the link hears and sends with :meth:`send`, without a second connection to the vehicle."""
        self._listeners.append(callback)

        def remove() -> None:
            with contextlib.suppress(ValueError):
                self._listeners.remove(callback)

        return remove

    # -- machinery ---------------------------------------------------------------------------------------------

    async def _run(
        self,
        machine: _Machine,
        start: Callable[[float], list[Any]],
        progress: Progress | None,
        stats: TransferStats | None,
    ) -> Any:
        if self._closed or not self._tasks:
            raise LinkError("link is not running: use 'async with VehicleLink(...)'")
        entry = _Active(machine=machine, done=asyncio.Event(), progress=progress, stats=stats)
        self._active.append(entry)
        try:
            self._send_all(start(self._clock()))
            await entry.done.wait()
        except asyncio.CancelledError:
            self._cancel(machine)
            raise
        finally:
            self._active.remove(entry)
        if entry.failure is not None:
            self._cancel(machine)
            raise LinkError(f"internal error in {type(machine).__name__}: {entry.failure}") from entry.failure
        return machine.outcome

    def _cancel(self, machine: _Machine) -> None:
        cancel = getattr(machine, "cancel", None)
        if cancel is not None:
            self._send_all(cancel(self._clock()))

    def _send_all(self, messages: list[Any]) -> None:
        for msg in messages:
            self._transport.send(msg)

    def _step(self, entry: _Active, feed: Callable[..., list[Any]], *args: Any) -> None:
        """Feed one machine; a bug in it (or in a progress callback) ends its call, never the reader or ticker."""
        try:
            self._send_all(feed(*args))
            if entry.progress is not None and entry.stats is not None:
                entry.progress(entry.stats)
        except Exception as error:
            _log.exception("protocol step failed")
            entry.failure = error
            entry.done.set()
            return
        if entry.machine.outcome is not None:
            entry.done.set()

    def _accept(self, msg: Any) -> bool:
        kind = msg.get_type()
        if kind not in ALLOWED_TYPES:
            return False
        if kind == "ADSB_VEHICLE":
            return True
        if self._peer is None:
            if not is_autopilot_heartbeat(msg):
                return False
            self._peer = Peer(
                own_system=self.config.system_id,
                own_component=self.config.component_id,
                target_system=msg.get_srcSystem(),
                target_component=msg.get_srcComponent(),
            )
            self._heartbeat.target_system = self._peer.target_system
            self._heartbeat.target_component = self._peer.target_component
            _log.info("vehicle found: system %d component %d", self._peer.target_system, self._peer.target_component)
        return bool(msg.get_srcSystem() == self._peer.target_system)

    async def _reader(self) -> None:
        while True:
            try:
                msg = await self._transport.recv()
            except TransportClosed:
                return
            if not self._accept(msg):
                continue
            for listener in list(self._listeners):
                try:
                    listener(msg)
                except Exception:
                    _log.exception("link listener failed")
            now = self._clock()
            if msg.get_type() == "ADSB_VEHICLE":
                self.traffic.on_message(msg, now)
                continue
            self._heartbeat.on_message(msg, now)
            if self._heartbeat.last is not None:
                self._vehicle_seen.set()
            self._telemetry.on_message(msg, now)
            self.clock.on_message(msg, now)
            for entry in list(self._active):
                self._step(entry, entry.machine.on_message, msg, now)

    def _watch_link(self, now: float) -> None:
        connected = self._heartbeat.connected(now)
        if self._peer is not None and connected != self._was_connected:
            if connected:
                _log.info("vehicle heartbeat (re)gained")
            else:
                _log.warning("link lost: no heartbeat for %.1f s", self._heartbeat.silence_s(now))
        self._was_connected = connected

    async def _ticker(self) -> None:
        while True:
            await asyncio.sleep(self.config.tick_s)
            now = self._clock()
            self._send_all(self._heartbeat.on_tick(now))
            self._watch_link(now)
            for entry in list(self._active):
                self._step(entry, entry.machine.on_tick, now)
