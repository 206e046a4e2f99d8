"""Byte transports for the simulator's MAVLink links: ``udpout:``, ``udpin:`` and ``tcpin:`` (pymavlink URL form).

Non-blocking sockets drained once per tick by the I/O loop. Each endpoint has its own MAVLink 2 codec (its own
sequence numbers and, optionally, its own signing key), so links are independent. ``udpout`` talks first (like
PX4 SITL, so MAVSDK's ``udpin://`` learns the vehicle); ``udpin`` answers whoever sent to it; ``tcpin`` accepts
any number of clients, each becoming a link of its own.
"""

from __future__ import annotations

import logging
import socket
import time
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from sim.messages import COMPONENT_ID, SYSTEM_ID

__all__ = ["Endpoint", "LinkSpec", "Listener", "open_link", "parse_url"]

log = logging.getLogger(__name__)

_MAX_UDP_PEERS = 4
_SIGNING_EPOCH_S = 1420070400  # 2015-01-01, the MAVLink signing timestamp origin


@dataclass(frozen=True, kw_only=True)
class LinkSpec:
    """A parsed link URL; ``key`` is an optional 32-byte MAVLink 2 signing key for this link only."""

    kind: str  # "udpout", "udpin", "tcpin"
    host: str
    port: int
    key: bytes | None = None

    @property
    def url(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> LinkSpec:
    """Parse ``udpout:HOST:PORT``, ``udpin:HOST:PORT`` or ``tcpin:HOST:PORT``, optionally ``...?key=HEX64``.

    Raises ``ValueError`` naming what is wrong.
    """
    text, _, query = url.partition("?")
    parts = text.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "tcpin"):
        raise ValueError(f"--mavlink: expected udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT, got {url!r}")
    kind, host, port_text = parts
    lowest = 1 if kind == "udpout" else 0  # a listening link may ask for an ephemeral port (0)
    if not port_text.isdigit() or not lowest <= int(port_text) < 65536:
        raise ValueError(f"--mavlink: port must be in {lowest}-65535, got {port_text!r} in {url!r}")
    key = None
    if query:
        name, _, value = query.partition("=")
        if name != "key" or len(value) != 64:
            raise ValueError(f"--mavlink: the only option is key=<64 hex digits>, got {query!r}")
        try:
            key = bytes.fromhex(value)
        except ValueError:
            raise ValueError(f"--mavlink: key must be 64 hex digits, got {value!r}") from None
    return LinkSpec(kind=kind, host=host or "0.0.0.0", port=int(port_text), key=key)


class _Writer:
    """File-like sink pymavlink's ``MAVLink.send`` writes packed bytes to."""

    def __init__(self, endpoint: Endpoint) -> None:
        self._endpoint = endpoint

    def write(self, data: bytes) -> None:
        self._endpoint.send_bytes(bytes(data))


class Endpoint:
    """One MAVLink link: a socket, its peers and its own MAVLink 2 codec."""

    def __init__(self, link_id: int, sock: socket.socket, kind: str, spec: LinkSpec, peer: Any = None) -> None:
        self.link_id = link_id
        self.sock = sock
        self.kind = kind
        self.spec = spec
        self.peers: list[Any] = [peer] if peer is not None else []
        self.mav = mavlink.MAVLink(_Writer(self), srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.mav.robust_parsing = True
        self.closed = False
        if spec.key is not None:
            self.mav.signing.secret_key = spec.key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id & 0xFF
            self.mav.signing.timestamp = int((time.time() - _SIGNING_EPOCH_S) * 1e5)
            self.mav.signing.allow_unsigned_callback = None
        if kind == "udpout":
            self.peers = [(spec.host, spec.port)]

    def send_bytes(self, data: bytes) -> None:
        for peer in list(self.peers):
            try:
                if self.kind == "tcp":
                    self.sock.sendall(data)
                else:
                    self.sock.sendto(data, peer)
            except BlockingIOError:
                log.debug("link %s: send buffer full, datagram dropped", self.spec.url)
            except OSError as error:
                log.debug("link %s: send failed: %s", self.spec.url, error)
                if self.kind == "tcp":
                    self.close()
                    return

    def send(self, msg: Any) -> None:
        if not self.closed and self.peers:
            self.mav.send(msg)

    def receive(self) -> list[Any]:
        """Drain the socket; return the parsed messages (bad packets, e.g. wrong signatures, are dropped)."""
        messages: list[Any] = []
        while not self.closed:
            try:
                data, address = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as error:
                log.debug("link %s: receive failed: %s", self.spec.url, error)
                if self.kind == "tcp":
                    self.close()
                break
            if self.kind == "tcp" and not data:
                self.close()
                break
            if self.kind == "udpin" and address not in self.peers:
                self.peers = [*self.peers, address][-_MAX_UDP_PEERS:]
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() != "BAD_DATA":
                    messages.append(msg)
        return messages

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.sock.close()


class Listener:
    """A ``tcpin`` server socket; ``accept`` returns new client endpoints."""

    def __init__(self, spec: LinkSpec, sock: socket.socket) -> None:
        self.spec = spec
        self.sock = sock

    def accept(self, next_id: int) -> list[Endpoint]:
        endpoints: list[Endpoint] = []
        while True:
            try:
                client, address = self.sock.accept()
            except (BlockingIOError, InterruptedError):
                return endpoints
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            endpoints.append(Endpoint(next_id + len(endpoints), client, "tcp", self.spec, peer=address))

    def close(self) -> None:
        self.sock.close()


def open_link(spec: LinkSpec, link_id: int) -> Endpoint | Listener:
    """Open the socket for ``spec`` (raises ``OSError`` if the address cannot be used)."""
    if spec.kind == "tcpin":
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((spec.host, spec.port))
            sock.listen(4)
        except OSError:
            sock.close()
            raise
        sock.setblocking(False)
        return Listener(spec, sock)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        if spec.kind == "udpin":
            sock.bind((spec.host, spec.port))
        else:
            sock.bind(("0.0.0.0", 0))
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return Endpoint(link_id, sock, spec.kind, spec)
