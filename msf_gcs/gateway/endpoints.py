"""asyncio MAVLink endpoints for the gateway's router: UDP server and client, TCP server and client.

Each endpoint turns sockets into router channels (``../shared/design/service.md`` 1.6):

* ``udpin:HOST:PORT``: one channel per remote (address, port); a peer silent for ``idle_s`` (10 s, as
  mavlink-server) is forgotten, so a restarted GCS on a new port gets a fresh channel;
* ``udpout:HOST:PORT``: one channel that sends to HOST:PORT (QGroundControl's autoconnect listens on 14550);
* ``tcpin:HOST:PORT``: one channel per accepted connection (as SITL's 5760), gone when it closes;
* ``tcp:HOST:PORT``: one client channel, reconnecting every second while the server is away.

``?key=<64 hex digits>`` after any of them signs that endpoint's channels (``vehicle_link.ChannelOptions.key``).

Port 0 lets the OS choose (read it back with :attr:`Endpoint.local_port`). Bytes go to the router as they come;
the router cuts them into frames. A TCP client that stops reading loses frames beyond ``max_buffer`` bytes
rather than growing memory without bound.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from vehicle_link.transport import normalise_url, split_key

__all__ = ["Endpoint", "EndpointUrl", "Hub", "open_endpoint", "parse_endpoint"]

_log = logging.getLogger(__name__)


class Hub(Protocol):
    """What an endpoint reports to (the gateway's switch)."""

    def open_channel(self, name: str, endpoint: Endpoint) -> None: ...

    def close_channel(self, name: str) -> None: ...

    def on_bytes(self, name: str, data: bytes, *, datagram: bool) -> None: ...


@dataclass(frozen=True)
class EndpointUrl:
    scheme: str
    host: str
    port: int
    key: bytes | None = None


def parse_endpoint(url: str) -> EndpointUrl:
    """``udpin:H:P`` / ``udpout:H:P`` / ``tcpin:H:P`` / ``tcp:H:P`` (also ``udpin://H:P``), optionally
    ``?key=<64 hex digits>`` (MAVLink 2 signing on that endpoint's channels); ValueError otherwise."""
    base, key = split_key(url)
    device = normalise_url(base)
    scheme, _, address = device.partition(":")
    if scheme not in ("udpin", "udpout", "tcpin", "tcp"):
        raise ValueError(f"{url!r}: the gateway takes udpin:, udpout:, tcpin: or tcp: HOST:PORT")
    host, _, port = address.rpartition(":")
    return EndpointUrl(scheme=scheme, host=host, port=int(port), key=key)


class Endpoint:
    """Base class: ``start()``, ``send(channel, raw)``, ``close()``; ``local_port`` once started."""

    def __init__(self, url: EndpointUrl, hub: Hub, prefix: str) -> None:
        self.url = url
        self.hub = hub
        self.prefix = prefix
        self.local_port = 0
        self.dropped = 0

    async def start(self) -> None:
        raise NotImplementedError

    def send(self, channel: str, raw: bytes) -> None:
        raise NotImplementedError

    def expire(self, now_s: float) -> None:
        """Forget idle peers (UDP server only)."""

    async def close(self) -> None:
        raise NotImplementedError


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, on_datagram: Callable[[bytes, Any], None]) -> None:
        self._on_datagram = on_datagram

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self._on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        _log.debug("datagram error: %s", exc)  # ICMP port unreachable while a peer is away


def _widen_buffer(transport: asyncio.DatagramTransport) -> None:
    """1 MB of receive buffer: a burst (a GCS's parameter requests, a stalled event loop) is queued, not lost."""
    sock = transport.get_extra_info("socket")
    if sock is not None:
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)


class UdpServer(Endpoint):
    """``udpin``: one channel per remote peer, forgotten after ``idle_s`` of silence."""

    def __init__(self, url: EndpointUrl, hub: Hub, prefix: str, idle_s: float = 10.0) -> None:
        super().__init__(url, hub, prefix)
        self.idle_s = idle_s
        self._transport: asyncio.DatagramTransport | None = None
        self._peers: dict[str, tuple[Any, float]] = {}

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._transport, _ = await loop.create_datagram_endpoint(
            lambda: _Datagrams(self._on_datagram), local_addr=(self.url.host, self.url.port)
        )
        _widen_buffer(self._transport)
        self.local_port = int(self._transport.get_extra_info("sockname")[1])

    def _on_datagram(self, data: bytes, addr: Any) -> None:
        name = f"{self.prefix}:{addr[0]}:{addr[1]}"
        if name not in self._peers:
            _log.info("%s: new peer %s:%s", self.prefix, addr[0], addr[1])
            self.hub.open_channel(name, self)
        self._peers[name] = (addr, time.monotonic())
        self.hub.on_bytes(name, data, datagram=True)

    def send(self, channel: str, raw: bytes) -> None:
        peer = self._peers.get(channel)
        if peer is not None and self._transport is not None and not self._transport.is_closing():
            self._transport.sendto(raw, peer[0])

    def expire(self, now_s: float) -> None:
        for name, (_, last) in list(self._peers.items()):
            if now_s - last > self.idle_s:
                _log.info("%s: peer %s silent for %.0f s: forgotten", self.prefix, name, self.idle_s)
                del self._peers[name]
                self.hub.close_channel(name)

    async def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
        for name in list(self._peers):
            self.hub.close_channel(name)
        self._peers.clear()


class UdpClient(Endpoint):
    """``udpout``: one channel sending to a fixed address; whatever comes back is read on the same socket."""

    def __init__(self, url: EndpointUrl, hub: Hub, prefix: str) -> None:
        super().__init__(url, hub, prefix)
        self._transport: asyncio.DatagramTransport | None = None

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._transport, _ = await loop.create_datagram_endpoint(
            lambda: _Datagrams(self._on_datagram), remote_addr=(self.url.host, self.url.port)
        )
        _widen_buffer(self._transport)
        self.local_port = int(self._transport.get_extra_info("sockname")[1])
        self.hub.open_channel(self.prefix, self)

    def _on_datagram(self, data: bytes, _addr: Any) -> None:
        self.hub.on_bytes(self.prefix, data, datagram=True)

    def send(self, channel: str, raw: bytes) -> None:
        if self._transport is not None and not self._transport.is_closing():
            self._transport.sendto(raw)

    async def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
        self.hub.close_channel(self.prefix)


class _Stream:
    """One TCP connection as a channel: a reader task and a bounded writer."""

    def __init__(self, name: str, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, owner: Endpoint) -> None:
        self.name, self.reader, self.writer, self.owner = name, reader, writer, owner

    async def pump(self, max_buffer: int) -> None:
        self.owner.hub.open_channel(self.name, self.owner)
        transport = self.writer.transport
        transport.set_write_buffer_limits(high=max_buffer)
        try:
            while data := await self.reader.read(65536):
                self.owner.hub.on_bytes(self.name, data, datagram=False)
        except (ConnectionError, OSError) as error:
            _log.info("%s: connection lost: %s", self.name, error)
        finally:
            self.owner.hub.close_channel(self.name)
            self.writer.close()

    def send(self, raw: bytes, max_buffer: int) -> None:
        transport = self.writer.transport
        if transport.is_closing() or transport.get_write_buffer_size() > max_buffer:
            self.owner.dropped += 1
            return
        self.writer.write(raw)


class TcpServer(Endpoint):
    """``tcpin``: one channel per accepted connection."""

    max_buffer = 1 << 20

    def __init__(self, url: EndpointUrl, hub: Hub, prefix: str) -> None:
        super().__init__(url, hub, prefix)
        self._server: asyncio.Server | None = None
        self._streams: dict[str, _Stream] = {}
        self._tasks: set[asyncio.Task[None]] = set()

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._accept, self.url.host, self.url.port)
        self.local_port = int(self._server.sockets[0].getsockname()[1])

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        name = f"{self.prefix}:{peer[0]}:{peer[1]}"
        stream = _Stream(name, reader, writer, self)
        self._streams[name] = stream
        try:
            await stream.pump(self.max_buffer)
        finally:
            self._streams.pop(name, None)

    def send(self, channel: str, raw: bytes) -> None:
        stream = self._streams.get(channel)
        if stream is not None:
            stream.send(raw, self.max_buffer)

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
        for stream in list(self._streams.values()):
            stream.writer.close()
        if self._server is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._server.wait_closed(), 2.0)


class TcpClient(Endpoint):
    """``tcp``: connect to a server, and again every ``retry_s`` while it is away."""

    max_buffer = 1 << 20

    def __init__(self, url: EndpointUrl, hub: Hub, prefix: str, retry_s: float = 1.0) -> None:
        super().__init__(url, hub, prefix)
        self.retry_s = retry_s
        self._stream: _Stream | None = None
        self._task: asyncio.Task[None] | None = None

    async def start(self) -> None:
        self._task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        while True:
            try:
                reader, writer = await asyncio.open_connection(self.url.host, self.url.port)
            except OSError:
                await asyncio.sleep(self.retry_s)
                continue
            self.local_port = int(writer.get_extra_info("sockname")[1])
            self._stream = _Stream(self.prefix, reader, writer, self)
            await self._stream.pump(self.max_buffer)
            self._stream = None
            await asyncio.sleep(self.retry_s)

    def send(self, channel: str, raw: bytes) -> None:
        if self._stream is not None:
            self._stream.send(raw, self.max_buffer)

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        if self._stream is not None:
            self._stream.writer.close()
            self.hub.close_channel(self.prefix)


def open_endpoint(url: str, hub: Hub, prefix: str, *, idle_s: float = 10.0) -> Endpoint:
    """The endpoint for ``url`` (not started); ``idle_s``: when a ``udpin`` peer is forgotten."""
    parsed = parse_endpoint(url)
    if parsed.scheme == "udpin":
        return UdpServer(parsed, hub, prefix, idle_s=idle_s)
    kinds: dict[str, type[Endpoint]] = {"udpout": UdpClient, "tcpin": TcpServer, "tcp": TcpClient}
    return kinds[parsed.scheme](parsed, hub, prefix)
