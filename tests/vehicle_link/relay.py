"""A lossy UDP relay for tests: drops, duplicates and reorders datagrams in both directions (seeded)."""

from __future__ import annotations

import asyncio
import random
from dataclasses import dataclass, field
from typing import Any


@dataclass
class RelayStats:
    forwarded: int = 0
    dropped: int = 0
    duplicated: int = 0
    delayed: int = 0


@dataclass
class LossyRelay:
    """Vehicle side listens on ``vehicle_port`` (ephemeral); datagrams go to ``ground`` and back to the last sender.

    Each datagram, each way: dropped with ``loss``; else sent, plus a duplicate with ``duplicate``; each copy is
    delayed by up to ``max_delay_s`` with probability ``reorder`` (so later datagrams overtake it)."""

    ground: tuple[str, int]
    loss: float = 0.3
    duplicate: float = 0.05
    reorder: float = 0.1
    max_delay_s: float = 0.03
    seed: int = 1
    stats: RelayStats = field(default_factory=RelayStats)
    _rng: random.Random = field(init=False)
    _vehicle_side: asyncio.DatagramTransport | None = None
    _ground_side: asyncio.DatagramTransport | None = None
    _vehicle_addr: Any = None

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    @property
    def vehicle_port(self) -> int:
        assert self._vehicle_side is not None
        port: int = self._vehicle_side.get_extra_info("sockname")[1]
        return port

    async def __aenter__(self) -> LossyRelay:
        loop = asyncio.get_running_loop()
        self._vehicle_side, _ = await loop.create_datagram_endpoint(
            lambda: _Side(self._from_vehicle), local_addr=("127.0.0.1", 0)
        )
        self._ground_side, _ = await loop.create_datagram_endpoint(
            lambda: _Side(self._from_ground), local_addr=("127.0.0.1", 0)
        )
        return self

    async def __aexit__(self, *exc: object) -> None:
        for side in (self._vehicle_side, self._ground_side):
            if side is not None:
                side.close()
        await asyncio.sleep(0)

    def _from_vehicle(self, data: bytes, addr: Any) -> None:
        self._vehicle_addr = addr
        assert self._ground_side is not None
        self._forward(self._ground_side, data, self.ground)

    def _from_ground(self, data: bytes, addr: Any) -> None:
        if self._vehicle_addr is not None and self._vehicle_side is not None:
            self._forward(self._vehicle_side, data, self._vehicle_addr)

    def _forward(self, side: asyncio.DatagramTransport, data: bytes, addr: Any) -> None:
        if self._rng.random() < self.loss:
            self.stats.dropped += 1
            return
        copies = 2 if self._rng.random() < self.duplicate else 1
        self.stats.duplicated += copies - 1
        loop = asyncio.get_running_loop()
        for _ in range(copies):
            if self._rng.random() < self.reorder:
                self.stats.delayed += 1
                loop.call_later(self._rng.uniform(0.001, self.max_delay_s), self._send, side, data, addr)
            else:
                self._send(side, data, addr)

    def _send(self, side: asyncio.DatagramTransport, data: bytes, addr: Any) -> None:
        if not side.is_closing():
            self.stats.forwarded += 1
            side.sendto(data, addr)


class _Side(asyncio.DatagramProtocol):
    def __init__(self, handler: Any) -> None:
        self._handler = handler

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self._handler(data, addr)


def free_udp_port() -> int:
    """An ephemeral UDP port that was free a moment ago (the OS picks it)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port
