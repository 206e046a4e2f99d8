"""The gateway: one router between the vehicle, the GCS endpoints, the service's VehicleLink and the broker.

    async with Gateway(GatewaySettings(vehicle_url=..., gcs_urls=(...), scenario=scenario), executor) as gw:
        await gw.link.wait_vehicle()
        ...                                  # GCSs fly the vehicle through gw; gw.link is the REST side's link

In ``msf-gcs serve`` the service opens its vehicle links through one factory: pass :meth:`Gateway.link_factory`
there, so the REST side's ``VehicleLink`` is the gateway's ``link`` channel, then ``start()`` the gateway.

Channels (``vehicle_link.Role``): the vehicle endpoint (``VEHICLE``), every GCS peer (``GCS``; REQUEST_DATA_STREAM
from GCSs is dropped, as mavp2p does), ``link`` (the service's own :class:`vehicle_link.VehicleLink`, 246/195 by
default, over an in-memory transport: ``SERVICE``) and, in ``mission="plan"`` mode, ``broker`` (the mission broker,
``SERVICE``, answering in the autopilot's name to GCSs only). Everything else passes byte for byte by the router's
rules, so a GCS sees the vehicle as if connected directly, plus the broker's heartbeat (component 195).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Any

from msf_gcs.gateway.broker import BrokeredMission, BrokerOptions, MissionBroker
from msf_gcs.gateway.endpoints import Endpoint, open_endpoint
from msf_gcs.gateway.planning import warm_up
from planners import Scenario
from vehicle_link import (
    ChannelOptions,
    Divert,
    LinkConfig,
    MemoryTransport,
    Role,
    Router,
    RouterConfig,
    RouterEvent,
    VehicleLink,
)
from vehicle_link.frames import SIGNING_EPOCH_UNIX_S

__all__ = ["Gateway", "GatewaySettings"]

_log = logging.getLogger(__name__)

REQUEST_DATA_STREAM = 66
LINK = "link"
BROKER = "broker"
_TO_GCS = frozenset({Role.GCS})
_SEVERITY_WARNING = 4


@dataclass(frozen=True, kw_only=True)
class GatewaySettings:
    """``mission``: ``plan`` (the broker plans GCS uploads on ``scenario``) or ``pass`` (a plain router)."""

    vehicle_url: str
    gcs_urls: tuple[str, ...]
    scenario: Scenario | None = None
    mission: str = "plan"
    broker: BrokerOptions = field(default_factory=BrokerOptions)
    router: RouterConfig = field(default_factory=RouterConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    udp_idle_s: float = 10.0
    warm_planner: bool = True

    def __post_init__(self) -> None:
        if self.mission not in ("plan", "pass"):
            raise ValueError(f"mission must be 'plan' or 'pass', got {self.mission!r}")
        if not self.gcs_urls:
            raise ValueError("gcs_urls: at least one GCS endpoint")
        if not self.udp_idle_s > 0:
            raise ValueError(f"udp_idle_s must be > 0 s, got {self.udp_idle_s}")
        if self.mission == "plan" and self.scenario is None:
            raise ValueError("scenario: planning GCS missions needs a scenario (or mission='pass')")


class _LinkPort:
    """The router end of the VehicleLink's in-memory transport."""

    def __init__(self, gateway: Gateway) -> None:
        self._gateway = gateway

    def deliver(self, data: bytes) -> None:
        self._gateway._from_local(LINK, data)


class Gateway:
    """See the module docstring; ``start()``/``stop()`` or ``async with``."""

    def __init__(
        self,
        settings: GatewaySettings,
        executor: Executor,
        *,
        on_mission: Callable[[BrokeredMission], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        signing = time.time() - clock() - SIGNING_EPOCH_UNIX_S  # the router's signing clock, from the wall clock
        self.router = Router(replace(settings.router, signing_offset_s=signing))
        self._executor = executor
        self._clock = clock
        self._endpoints: dict[str, Endpoint] = {}
        self._roles: dict[Endpoint, ChannelOptions] = {}
        self.vehicle_endpoint = open_endpoint(settings.vehicle_url, self, "vehicle", idle_s=settings.udp_idle_s)
        self.gcs_endpoints = [
            open_endpoint(url, self, f"gcs{i}", idle_s=settings.udp_idle_s) for i, url in enumerate(settings.gcs_urls)
        ]
        self._roles[self.vehicle_endpoint] = ChannelOptions(role=Role.VEHICLE, key=self.vehicle_endpoint.url.key)
        for link_id, endpoint in enumerate(self.gcs_endpoints, start=1):
            self._roles[endpoint] = ChannelOptions(
                role=Role.GCS, block_in=frozenset({REQUEST_DATA_STREAM}), key=endpoint.url.key, link_id=link_id
            )
        self._on_mission = on_mission
        self._link: VehicleLink | None = None
        self._link_transport: MemoryTransport | None = None
        self.broker: MissionBroker | None = None
        self._housekeeping: asyncio.Task[None] | None = None
        self._warm_up: asyncio.Future[Any] | None = None
        self._events_seen = 0

    @property
    def planner_warm(self) -> bool:
        """True once the planner's warm-up plan (started by :meth:`start`) has finished: on a fresh install it
        compiles the kernels, so the first upload before then waits for that (seconds to minutes)."""
        return self._warm_up is None or self._warm_up.done()

    @property
    def link(self) -> VehicleLink:
        """The service's own link to the vehicle (made by :meth:`link_factory`, or by :meth:`start`)."""
        if self._link is None:
            raise RuntimeError("no vehicle link yet: call link_factory() or start() first")
        return self._link

    def link_factory(self, url: str, config: LinkConfig) -> VehicleLink:
        """The ``VehicleLink`` for ``url`` (the gateway's vehicle URL), attached to the router over an in-memory
        transport with ``config``'s ids and timers: the seam ``msf-gcs serve`` opens its vehicle links through
        (``msf_gcs.vehicles.LinkFactory``). Called once; the mission broker is built on that link."""
        if url != self.settings.vehicle_url:
            raise ValueError(f"the gateway serves the vehicle {self.settings.vehicle_url!r}, not {url!r}")
        if self._link is not None:
            return self._link
        self._link_transport = MemoryTransport(config.system_id, config.component_id)
        self._link_transport.connect(_LinkPort(self))
        self.router.add_channel(LINK, ChannelOptions(role=Role.SERVICE))
        self._link = VehicleLink(self._link_transport, config, clock=self._clock)
        if self.settings.scenario is not None and self.settings.mission == "plan":
            broker = MissionBroker(
                scenario=self.settings.scenario,
                executor=self._executor,
                link=self._link,
                send=lambda raw: self._from_local(BROKER, raw, only_roles=_TO_GCS),
                options=self.settings.broker,
                on_mission=self._on_mission,
                clock=self._clock,
            )
            self.router.add_channel(BROKER, ChannelOptions(role=Role.SERVICE, learn=False, routed=False))
            self.router.add_divert(Divert(match=broker.wants, to=BROKER, instead_of=frozenset(Role)))
            self.router.add_divert(Divert(match=broker.wants_progress, to=BROKER, instead_of=_TO_GCS))
            self.broker = broker
        return self._link

    async def __aenter__(self) -> Gateway:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    async def start(self) -> None:
        """Open the endpoints, start the link (made now with ``settings.link`` unless :meth:`link_factory` made
        it), the broker and the housekeeping; warm the planner pool."""
        link = self.link_factory(self.settings.vehicle_url, self.settings.link)
        for endpoint in (self.vehicle_endpoint, *self.gcs_endpoints):
            await endpoint.start()
        link.start()
        if self.broker is not None:
            self.broker.start()
            await self.broker.ready()
            if self.settings.warm_planner and self.settings.scenario is not None:
                self._warm_up = asyncio.get_running_loop().run_in_executor(
                    self._executor, warm_up, self.settings.scenario, self.settings.broker.planner
                )
        self._housekeeping = asyncio.create_task(self._housekeep())

    async def stop(self) -> None:
        if self._housekeeping is not None:
            self._housekeeping.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._housekeeping
        if self.broker is not None:
            await self.broker.stop()
        if self._link is not None:
            await self._link.close()
        for endpoint in (*self.gcs_endpoints, self.vehicle_endpoint):
            await endpoint.close()

    @property
    def events(self) -> list[RouterEvent]:
        return list(self.router.events)

    # -- the switch (endpoints report here) --------------------------------------------------------------------

    def open_channel(self, name: str, endpoint: Endpoint) -> None:
        if name not in self._endpoints:
            self._endpoints[name] = endpoint
            self.router.add_channel(name, self._roles[endpoint])

    def close_channel(self, name: str) -> None:
        if self._endpoints.pop(name, None) is not None:
            self.router.remove_channel(name)

    def on_bytes(self, name: str, data: bytes, *, datagram: bool) -> None:
        if name in self._endpoints:
            self._dispatch(self.router.on_bytes(name, data, self._clock(), datagram=datagram))

    def _from_local(self, name: str, raw: bytes, *, only_roles: frozenset[Role] | None = None) -> None:
        self._dispatch(self.router.on_frame(name, raw, self._clock(), only_roles=only_roles))

    def _dispatch(self, out: list[tuple[str, bytes]]) -> None:
        for name, raw in out:
            if name == LINK:
                assert self._link_transport is not None
                self._link_transport.deliver(raw)
            elif name == BROKER:
                assert self.broker is not None
                self.broker.on_frame(raw)
            else:
                endpoint = self._endpoints.get(name)
                if endpoint is not None:
                    endpoint.send(name, raw)

    async def _housekeep(self) -> None:
        while True:
            await asyncio.sleep(1.0)
            now = self._clock()
            for endpoint in (self.vehicle_endpoint, *self.gcs_endpoints):
                endpoint.expire(now)
            self.router.on_tick(now)
            self._announce_events()

    def _announce_events(self) -> None:
        events = list(self.router.events)
        fresh, self._events_seen = events[self._events_seen :], len(events)
        for event in fresh:
            if self.broker is not None:
                self.broker.statustext(f"msf: {event.kind.replace('_', ' ')} on {event.channel}", _SEVERITY_WARNING)
