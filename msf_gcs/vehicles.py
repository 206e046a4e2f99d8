"""The vehicles the service talks to: one :class:`~vehicle_link.VehicleLink` per ``--vehicle`` connection.

Every link is opened by one factory, :func:`open_vehicle_link` (``LinkFactory``), passed into ``create_app``. This is
the seam for the MAVLink gateway (issue 9): it replaces the factory with one that attaches the ``VehicleLink`` to
its router over an in-memory transport, and nothing else in the service changes.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from vehicle_link import (
    CommandTimings,
    HeartbeatTimings,
    LinkConfig,
    LinkError,
    MavutilTransport,
    TelemetrySnapshot,
    TransferTimings,
    VehicleLink,
)

__all__ = ["LinkFactory", "Vehicle", "VehicleManager", "link_config", "open_vehicle_link", "snapshot_dict"]

_log = logging.getLogger(__name__)

LinkFactory = Callable[[str, LinkConfig], VehicleLink]

SERVICE_SYSTEM_ID = 246  # not MAVSDK's 245: a MAVSDK GCS routed through us would collide (service.md 1.3)
SERVICE_COMPONENT_ID = 195  # MAV_COMP_ID_PATHPLANNER


def link_config(time_scale: float = 1.0) -> LinkConfig:
    """Our ids and the protocol timers; ``time_scale`` < 1 for a simulator running faster than real time."""
    return LinkConfig(
        system_id=SERVICE_SYSTEM_ID,
        component_id=SERVICE_COMPONENT_ID,
        transfer=TransferTimings(retry_s=0.5 * time_scale, request_retry_s=0.25 * time_scale, inactivity_timeout_s=5.0),
        command=CommandTimings(retry_s=max(1.0 * time_scale, 0.05), attempts=5, in_progress_timeout_s=30.0),
        heartbeat=HeartbeatTimings(),
    )


def open_vehicle_link(url: str, config: LinkConfig) -> VehicleLink:
    """The default factory: a pymavlink connection (``udpin:``, ``udpout:``, ``tcp:``, serial)."""
    transport = MavutilTransport(url, system_id=config.system_id, component_id=config.component_id)
    return VehicleLink(transport, config)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def snapshot_dict(snap: TelemetrySnapshot) -> dict[str, Any]:
    """A JSON-ready telemetry snapshot (NaN, "not received yet", as null)."""
    return {
        "mode": snap.mode,
        "armed": snap.armed,
        "landed_state": snap.landed_state,
        "position": {
            "lat_deg": _finite(snap.lat_deg),
            "lon_deg": _finite(snap.lon_deg),
            "alt_amsl_m": _finite(snap.alt_amsl_m),
            "alt_rel_m": _finite(snap.alt_rel_m),
            "pos_ned_m": [_finite(v) for v in snap.pos_ned_m],
            "vel_ned_mps": [_finite(v) for v in snap.vel_ned_mps],
            "yaw_deg": _finite(math.degrees(snap.yaw_rad)),
        },
        "home": {
            "lat_deg": _finite(snap.home_lat_deg),
            "lon_deg": _finite(snap.home_lon_deg),
            "alt_amsl_m": _finite(snap.home_alt_amsl_m),
        },
        "battery": {"remaining_pct": snap.battery_remaining_pct, "voltage_v": _finite(snap.battery_voltage_v)},
        "mission": {"seq": snap.mission_seq, "total": snap.mission_total, "last_reached_seq": snap.last_reached_seq},
    }


@dataclass
class Vehicle:
    """One connection: its link, the vehicle's system id once heard, and who is using it."""

    url: str
    link: VehicleLink
    sysid: int | None = None
    busy_with: str | None = None
    waiter: asyncio.Task[None] | None = None
    statustext_seen: int = 0
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def connected(self) -> bool:
        return self.sysid is not None and self.link.connected

    def describe(self) -> dict[str, Any]:
        stats = self.link.last_stats
        return {
            "sysid": self.sysid,
            "url": self.url,
            "connected": self.connected,
            "busy_with": self.busy_with,
            **snapshot_dict(self.link.telemetry),
            "link": {
                "last_transfer": None
                if stats is None
                else {"total": stats.total, "done": stats.done, "resends": stats.resends, "sent": stats.messages_sent}
            },
        }


class VehicleManager:
    """Opens every configured link through ``factory`` and finds each vehicle's system id in the background."""

    def __init__(self, urls: tuple[str, ...], *, factory: LinkFactory, config: LinkConfig, wait_s: float) -> None:
        self._urls = urls
        self._factory = factory
        self._config = config
        self._wait_s = wait_s
        self.vehicles: list[Vehicle] = []
        self.on_found: Callable[[Vehicle], None] | None = None

    async def start(self) -> None:
        for url in self._urls:
            link = self._factory(url, self._config)
            link.start()
            vehicle = Vehicle(url=url, link=link)
            vehicle.waiter = asyncio.create_task(self._find(vehicle))
            self.vehicles.append(vehicle)

    async def _find(self, vehicle: Vehicle) -> None:
        while True:
            try:
                heartbeat = await vehicle.link.wait_vehicle(timeout_s=self._wait_s)
            except LinkError:
                _log.warning("no vehicle on %s yet", vehicle.url)
                continue
            vehicle.sysid = vehicle.link.peer.target_system
            _log.info("vehicle %d on %s (type %s)", vehicle.sysid, vehicle.url, getattr(heartbeat, "mav_type", "?"))
            if self.on_found is not None:
                self.on_found(vehicle)
            return

    @property
    def all_found(self) -> bool:
        return all(v.sysid is not None for v in self.vehicles)

    def get(self, sysid: int) -> Vehicle | None:
        return next((v for v in self.vehicles if v.sysid == sysid), None)

    async def close(self) -> None:
        for vehicle in reversed(self.vehicles):
            if vehicle.waiter is not None:
                vehicle.waiter.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await vehicle.waiter
            await vehicle.link.close()


def new_texts(before: tuple[str, ...], after: tuple[str, ...]) -> tuple[str, ...]:
    """The STATUSTEXT lines in ``after`` (a sliding window of the latest) that ``before`` did not have yet."""
    if after == before:
        return ()
    for shift in range(len(before) + 1):
        kept = before[shift:]
        if after[: len(kept)] == kept:
            return after[len(kept) :]
    return after


async def watch_statustext(
    manager: VehicleManager, publish: Callable[[Vehicle, str], None], period_s: float = 0.2
) -> None:
    """Report every new STATUSTEXT of every vehicle through ``publish`` (runs until cancelled)."""
    seen: dict[int, tuple[str, ...]] = {}
    while True:
        for vehicle in manager.vehicles:
            if vehicle.sysid is None:
                continue
            texts = vehicle.link.telemetry.statustext
            for text in new_texts(seen.get(id(vehicle), ()), texts):
                publish(vehicle, text)
            seen[id(vehicle)] = texts
        await asyncio.sleep(period_s)
