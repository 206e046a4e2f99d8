"""Hostile frame streams for the gateway (router + broker + VehicleLink), shared by the test and the benchmark.

``hostile_streams()`` draws streams of byte chunks, each for one of three GCS peers, mixing well-formed mission
traffic (uploads that stop half-way, two GCSs at once, downloads, clears, set-current), other messages, frames
claiming the vehicle's system id, unknown message ids, wrong CRCs, truncated frames, bit flips, floods and
random bytes. :class:`Harness` is a real :class:`~msf_gcs.gateway.Gateway` whose endpoints never open a socket:
chunks go straight into its switch, what it sends is recorded, and a simulated vehicle heartbeat keeps the
vehicle link alive (its uploads go nowhere, so they run into their timeouts, as over a dead radio).
"""

from __future__ import annotations

import asyncio
import logging
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

from hypothesis import strategies as st

from msf_gcs.gateway import BrokerOptions, Gateway, GatewaySettings
from planners import Scenario
from tests.vehicle_link.mav_nodes import Node
from vehicle_link import ServerTimings, parse_frame

GCS_IDS = [(255, 190), (245, 190), (1, 1)]  # QGC, MAVSDK, and one that claims the vehicle's address
CHANNELS = ["gcs0:127.0.0.1:1", "gcs0:127.0.0.1:2", "gcs1:127.0.0.1:3"]


def _mission_frame(node: Node, draw: st.DrawFn) -> bytes:
    kind = draw(st.sampled_from(["count", "item", "list", "request", "ack", "clear", "current", "fence"]))
    target = draw(st.sampled_from([(1, 1), (1, 1), (1, 0), (1, 195), (2, 1), (0, 0)]))
    if kind == "count":
        return node.frame("mission_count", *target, draw(st.integers(0, 120)), 0)
    if kind == "fence":
        return node.frame("mission_count", *target, draw(st.integers(0, 5)), draw(st.integers(1, 2)))
    if kind == "item":
        floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.just(0.0))
        return node.frame(
            "mission_item_int", *target, draw(st.integers(0, 120)), draw(st.sampled_from([0, 2, 3, 6, 10, 1, 255])),
            draw(st.sampled_from([16, 22, 21, 20, 19, 178, 177, 112, 17, 0, 65535])), draw(st.integers(0, 2)),
            draw(st.integers(0, 1)), draw(floats), draw(floats), draw(floats), draw(floats),
            draw(st.integers(473970000, 473990000) | st.integers(-(2**31), 2**31 - 1)),
            draw(st.integers(85450000, 85470000) | st.integers(-(2**31), 2**31 - 1)), draw(floats),
            draw(st.sampled_from([0, 0, 1, 2, 7])),
        )  # fmt: skip
    if kind == "list":
        return node.frame("mission_request_list", *target, 0)
    if kind == "request":
        return node.frame("mission_request_int", *target, draw(st.integers(0, 120)), 0)
    if kind == "ack":
        return node.frame("mission_ack", *target, draw(st.integers(0, 15)), 0)
    if kind == "clear":
        return node.frame("mission_clear_all", *target, 0)
    return node.frame("mission_set_current", *target, draw(st.integers(0, 120)))


def _mangle(raw: bytes, draw: st.DrawFn) -> bytes:
    if len(raw) < 8:
        return raw
    how = draw(st.sampled_from(["keep", "keep", "keep", "flip", "truncate", "crc", "unknown", "junk"]))
    if how == "flip":
        at = draw(st.integers(0, len(raw) - 1))
        return raw[:at] + bytes([raw[at] ^ (1 << draw(st.integers(0, 7)))]) + raw[at + 1 :]
    if how == "truncate":
        return raw[: draw(st.integers(0, len(raw) - 1))]
    if how == "crc":
        return raw[:-2] + bytes([raw[-2] ^ 0xFF, raw[-1]])
    if how == "unknown":  # a message id no dialect here knows, CRC unverifiable
        return bytes([0xFD, 3, 0, 0, raw[4], raw[5], raw[6], 0x77, 0x77, 0x07, 1, 2, 3, 0x55, 0xAA])
    if how == "junk":
        return draw(st.binary(min_size=1, max_size=60))
    return raw


@st.composite
def hostile_streams(draw: st.DrawFn, max_chunks: int = 25) -> list[tuple[int, bytes]]:
    """A list of (channel index, chunk of bytes)."""
    nodes = [Node(*ids) for ids in GCS_IDS]
    stream: list[tuple[int, bytes]] = []
    for _ in range(draw(st.integers(1, max_chunks))):
        peer = draw(st.integers(0, len(CHANNELS) - 1))
        node = nodes[draw(st.integers(0, len(nodes) - 1))]
        choice = draw(st.sampled_from(["mission", "mission", "mission", "heartbeat", "command", "flood", "random"]))
        if choice == "mission":
            raw = _mission_frame(node, draw)
        elif choice == "heartbeat":
            raw = node.heartbeat(autopilot=draw(st.booleans()))
        elif choice == "command":
            raw = node.frame("command_long", 1, 1, draw(st.integers(0, 65535)), 0, *([0.0] * 7))
        elif choice == "flood":
            raw = b"".join(node.heartbeat() for _ in range(draw(st.integers(10, 100))))
        else:
            raw = draw(st.binary(max_size=80))
        stream.append((peer, _mangle(raw, draw) if raw else raw))
    return stream


class _Dummy:
    """An endpoint that records instead of sending."""

    def __init__(self, sent: list[tuple[str, bytes]]) -> None:
        self.sent = sent

    def send(self, channel: str, raw: bytes) -> None:
        self.sent.append((channel, raw))


class _Errors(logging.Handler):
    def __init__(self) -> None:
        super().__init__(level=logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@dataclass
class Harness:
    """A gateway fed without sockets. ``crashes`` lists exceptions and ERROR log records; ``sent`` the output."""

    scenario: Scenario
    executor: Executor
    sent: list[tuple[str, bytes]] = field(default_factory=list)
    crashes: list[str] = field(default_factory=list)
    frames_in: int = 0
    gateway: Any = None

    async def __aenter__(self) -> Harness:
        timings = ServerTimings(inactivity_timeout_s=0.3, request_retry_s=0.02, ack_hold_max_s=0.2, keepalive_s=0.03)
        settings = GatewaySettings(
            vehicle_url="udpin:127.0.0.1:0", gcs_urls=("udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"),
            scenario=self.scenario, broker=BrokerOptions(timings=timings, tick_s=0.01), warm_planner=False,
        )  # fmt: skip
        self.gateway = gateway = Gateway(settings, self.executor)
        dummy = _Dummy(self.sent)
        for endpoint in (gateway.vehicle_endpoint, *gateway.gcs_endpoints):
            endpoint.send = dummy.send  # type: ignore[method-assign]
        self._errors = _Errors()
        logging.getLogger().addHandler(self._errors)
        asyncio.get_running_loop().set_exception_handler(lambda _loop, ctx: self.crashes.append(str(ctx)))
        gateway.link_factory(settings.vehicle_url, settings.link).start()
        assert gateway.broker is not None
        gateway.broker.start()
        await gateway.broker.ready()
        gateway.open_channel("vehicle", gateway.vehicle_endpoint)
        for name in CHANNELS:
            gateway.open_channel(name, gateway.gcs_endpoints[0 if name.startswith("gcs0") else 1])
        self._vehicle = Node(1, 1)
        await self.beat()
        await gateway.link.wait_vehicle(timeout_s=2)
        return self

    async def beat(self) -> None:
        """A vehicle heartbeat, so the link stays 'connected' and uploads are attempted."""
        self.gateway.on_bytes("vehicle", self._vehicle.heartbeat(autopilot=True), datagram=True)
        await asyncio.sleep(0)

    async def feed(self, stream: list[tuple[int, bytes]]) -> None:
        for index, (peer, chunk) in enumerate(stream):
            self.frames_in += 1
            try:
                self.gateway.on_bytes(CHANNELS[peer], chunk, datagram=peer != 2)
            except Exception as error:  # a crash: the gateway must take any bytes
                self.crashes.append(f"{type(error).__name__}: {error}")
            if index % 8 == 0:
                await self.beat()
                await asyncio.sleep(0.001)

    async def __aexit__(self, *exc: object) -> None:
        await asyncio.sleep(0.05)
        try:
            await self.gateway.broker.stop()  # re-raises what killed one of its tasks
        except Exception as error:
            self.crashes.append(f"broker task: {type(error).__name__}: {error}")
        await self.gateway.link.close()
        logging.getLogger().removeHandler(self._errors)
        self.crashes.extend(f"log: {r.getMessage()}" for r in self._errors.records)

    def check_output(self) -> list[str]:
        """Problems with what went out: every datagram one whole checked frame, none back to a non-GCS sender."""
        problems = []
        for channel, raw in self.sent:
            frame = parse_frame(raw)
            if frame is None:
                problems.append(f"{channel}: unparseable output")
            elif channel == "vehicle" and frame.src_system == 1 and frame.src_component == 1:
                problems.append("the vehicle's own address sent to the vehicle")
        return problems
