"""Transports: how MAVLink messages get to and from the vehicle.

A transport sends pymavlink message objects and delivers received ones; it knows nothing of protocols.
Two implementations:

* :class:`MavutilTransport` opens a pymavlink connection string (``udpin:HOST:PORT``, ``udpout:HOST:PORT``,
  ``tcp:HOST:PORT``, ``tcpin:HOST:PORT``, ``/dev/ttyUSB0`` with ``baud``; ``udpin://HOST:PORT`` style is accepted
  too), always speaking MAVLink 2 with the ``common`` dialect, optionally signed;
* :func:`memory_pair` returns two connected in-memory transports for tests; messages still go through the MAVLink 2
  encoder and parser, so headers, ids and float32 rounding are real.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any, Protocol

from pymavlink import mavutil

from vehicle_link.mavlink import dialect

__all__ = [
    "ByteSink",
    "MavutilTransport",
    "MemoryTransport",
    "Transport",
    "TransportClosed",
    "memory_pair",
    "normalise_url",
    "split_key",
]

_log = logging.getLogger(__name__)


class TransportClosed(Exception):  # noqa: N818 - a state, not an error of the caller
    """The transport has been closed; no more messages will arrive."""


class Transport(Protocol):
    """The tiny interface :class:`~vehicle_link.link.VehicleLink` needs."""

    def send(self, msg: Any) -> None:
        """Encode and send one message (never blocks; a datagram transport may lose it)."""

    async def recv(self) -> Any:
        """The next received message; raises :class:`TransportClosed` once closed."""

    def close(self) -> None:
        """Release the connection; pending and later ``recv`` calls raise :class:`TransportClosed`."""


_CLOSED = object()


class _Inbox:
    def __init__(self) -> None:
        self._queue: asyncio.Queue[Any] = asyncio.Queue()
        self.closed = False

    def put(self, msg: Any) -> None:
        if not self.closed:
            self._queue.put_nowait(msg)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._queue.put_nowait(_CLOSED)

    async def get(self) -> Any:
        if self.closed and self._queue.empty():
            raise TransportClosed
        msg = await self._queue.get()
        if msg is _CLOSED:
            self._queue.put_nowait(_CLOSED)
            raise TransportClosed
        return msg


class ByteSink(Protocol):
    """Whatever receives the encoded bytes of a :class:`MemoryTransport` (its peer, or a router channel)."""

    def deliver(self, data: bytes) -> None: ...


class MemoryTransport:
    """One end of an in-memory link (see :func:`memory_pair`).

    :meth:`connect` may also take any :class:`ByteSink`, and :meth:`deliver` feeds this end raw bytes: so a
    :class:`~vehicle_link.link.VehicleLink` can be one channel of an in-process router."""

    def __init__(self, system_id: int, component_id: int) -> None:
        self._encoder = dialect.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._decoder = dialect.MAVLink(None)
        self._inbox = _Inbox()
        self._peer: ByteSink | None = None
        self.sent: list[str] = []
        self.drop: Callable[[Any], bool] | None = None

    def connect(self, peer: ByteSink) -> None:
        self._peer = peer

    def send(self, msg: Any) -> None:
        if self._inbox.closed or self._peer is None:
            return
        self.sent.append(msg.get_type())
        if self.drop is not None and self.drop(msg):
            return
        data = bytes(msg.pack(self._encoder))
        self._encoder.seq = (self._encoder.seq + 1) % 256  # as MAVLink.send does: a router tells repeats by seq
        self._peer.deliver(data)

    def deliver(self, data: bytes) -> None:
        """Parse received bytes (whole frames) into this end's inbox."""
        for msg in self._decoder.parse_buffer(data) or []:
            self._inbox.put(msg)

    async def recv(self) -> Any:
        return await self._inbox.get()

    def close(self) -> None:
        self._inbox.close()
        if isinstance(self._peer, MemoryTransport):
            self._peer._inbox.close()


def memory_pair(
    ground_ids: tuple[int, int] = (246, 195), vehicle_ids: tuple[int, int] = (1, 1)
) -> tuple[MemoryTransport, MemoryTransport]:
    """Two connected in-memory transports: (ground end, vehicle end)."""
    ground = MemoryTransport(*ground_ids)
    vehicle = MemoryTransport(*vehicle_ids)
    ground.connect(vehicle)
    vehicle.connect(ground)
    return ground, vehicle


def split_key(url: str) -> tuple[str, bytes | None]:
    """``URL?key=HEX64`` -> (URL, the 32-byte key); a URL without ``?`` -> (URL, None). Raises ValueError."""
    base, _, query = url.partition("?")
    if not query:
        return base, None
    name, _, value = query.partition("=")
    if name != "key" or len(value) != 64:
        raise ValueError(f"{url!r}: the only URL option is key=<64 hex digits>")
    try:
        return base, bytes.fromhex(value)
    except ValueError:
        raise ValueError(f"{url!r}: key must be 64 hex digits") from None


_DEVICE_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:", "/dev/", "COM")


def normalise_url(url: str) -> str:
    """A pymavlink device string from ``url``; raises ValueError for an unknown form.

    ``udpin://h:p`` -> ``udpin:h:p``; ``udp://:p`` -> ``udpin:0.0.0.0:p``;
    ``serial:///dev/ttyUSB0`` -> ``/dev/ttyUSB0``."""
    for scheme in ("udpin", "udpout", "udp", "tcpin", "tcp", "serial"):
        prefix = scheme + "://"
        if url.startswith(prefix):
            rest = url[len(prefix) :]
            if scheme == "serial":
                url = rest
                break
            if rest.startswith(":"):
                rest = "0.0.0.0" + rest
            url = f"{'udpin' if scheme == 'udp' else scheme}:{rest}"
            break
    if not url.startswith(_DEVICE_PREFIXES):
        raise ValueError(
            f"unknown connection string {url!r}: use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or /dev/..."
        )
    if url.startswith(("udp", "tcp")):
        _scheme, _, address = url.partition(":")
        host, _, port = address.rpartition(":")
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"connection string {url!r}: expected {_scheme}:HOST:PORT")
    return url


class MavutilTransport:
    """A pymavlink ``mavutil`` connection, read from the asyncio loop without threads.

    ``signing_key`` (32 bytes, or ``?key=<64 hex digits>`` after the URL, as ``msf-gcs sim --mavlink`` takes it)
    signs every outgoing message and rejects unsigned incoming ones (unless ``allow_unsigned`` is true). The
    connection is MAVLink 2, ``common`` dialect, whatever ``mavutil`` selected."""

    def __init__(
        self,
        url: str,
        *,
        system_id: int = 246,
        component_id: int = 195,
        baud: int = 57600,
        signing_key: bytes | None = None,
        allow_unsigned: bool = False,
    ) -> None:
        self.url = url
        url, url_key = split_key(url)
        signing_key = signing_key if signing_key is not None else url_key
        if signing_key is not None and len(signing_key) != 32:
            raise ValueError(f"signing_key must be 32 bytes, got {len(signing_key)}")
        device = normalise_url(url)
        conn = mavutil.mavlink_connection(
            device, baud=baud, source_system=system_id, source_component=component_id, autoreconnect=False
        )
        # one dialect and MAVLink 2 always, independent of mavutil's global dialect and the MAVLINK20 variable
        conn.mav = dialect.MAVLink(conn, srcSystem=system_id, srcComponent=component_id)
        conn.mav.robust_parsing = True
        conn.first_byte = False
        conn.WIRE_PROTOCOL_VERSION = "2.0"
        if signing_key is not None:
            allow = (lambda _mav, _msgid: True) if allow_unsigned else None
            conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=allow, link_id=1)
        self._conn = conn
        self._inbox = _Inbox()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._poll: asyncio.TimerHandle | None = None
        # UDP keeps one socket: the loop watches it. TCP-in swaps its fd on accept and serial may not be
        # selectable, so those are polled every ``poll_s``.
        self._watch_fd = isinstance(conn, mavutil.mavudp)
        self.poll_s = 0.002
        self.bad_data = 0

    @property
    def local_port(self) -> int:
        """The local port of a ``udpin``/``tcpin`` connection (so ``udpin:HOST:0`` can let the OS pick one)."""
        sock = getattr(self._conn, "listen", None) or getattr(self._conn, "port", None)
        if sock is None or not hasattr(sock, "getsockname"):
            raise ValueError(f"{self.url}: not a socket connection")
        port: int = sock.getsockname()[1]
        return port

    def _attach(self) -> None:
        if self._loop is None and not self._inbox.closed:
            self._loop = asyncio.get_running_loop()
            if self._watch_fd:
                self._loop.add_reader(self._conn.fd, self._on_readable)
            else:
                self._poll = self._loop.call_later(self.poll_s, self._poll_once)

    def _poll_once(self) -> None:
        self._on_readable()
        if self._loop is not None and not self._inbox.closed:
            self._poll = self._loop.call_later(self.poll_s, self._poll_once)

    def _on_readable(self) -> None:
        for _ in range(256):  # bounded, so one busy socket cannot starve the loop
            try:
                msg = self._conn.recv_msg()
            except OSError as error:
                _log.warning("receive failed on %s: %s", self.url, error)
                return
            if msg is None:
                return
            if msg.get_type() == "BAD_DATA":
                self.bad_data += 1
                continue
            self._inbox.put(msg)

    def send(self, msg: Any) -> None:
        if self._inbox.closed:
            return
        try:
            self._conn.mav.send(msg)
        except OSError as error:
            _log.debug("send failed on %s: %s", self.url, error)

    async def recv(self) -> Any:
        self._attach()
        return await self._inbox.get()

    def close(self) -> None:
        if self._inbox.closed:
            return
        self._inbox.close()
        if self._poll is not None:
            self._poll.cancel()
        elif self._loop is not None and not self._loop.is_closed():
            self._loop.remove_reader(self._conn.fd)
        self._conn.close()
