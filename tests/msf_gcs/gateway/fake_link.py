"""A stand-in for ``VehicleLink`` in broker tests: records uploads, answers as told, never touches a socket."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from typing import Any

from tests.vehicle_link.mav_nodes import Node
from vehicle_link import MissionItem, Peer


class FakeLink:
    def __init__(self, *, delay_s: float = 0.0, error: BaseException | None = None) -> None:
        self.connected = True
        self.transfer_running = False
        self.peer = Peer(target_system=1, target_component=1)
        self.delay_s = delay_s
        self.error = error
        self.uploads: list[list[MissionItem]] = []
        self.stored: list[MissionItem] = []
        self.cleared = 0
        self.sent: list[Any] = []
        self.cancelled = 0

    async def upload_mission(self, items: Sequence[MissionItem]) -> None:
        self.uploads.append(list(items))
        self.transfer_running = True
        try:
            await asyncio.sleep(self.delay_s)
        except asyncio.CancelledError:
            self.cancelled += 1
            raise
        finally:
            self.transfer_running = False
        if self.error is not None:
            raise self.error
        self.stored = list(items)

    async def clear_mission(self) -> None:
        self.cleared += 1
        self.stored = []

    def send(self, msg: Any) -> None:
        self.sent.append(msg)


class GcsSide:
    """Collects what a broker sends towards GCSs, decoded, and builds what a GCS sends it."""

    def __init__(self, system: int = 255, component: int = 190) -> None:
        self.node = Node(system, component)
        self.received: list[Any] = []
        self.raw: list[bytes] = []
        self._decoder = Node(0, 0)

    def sink(self) -> Callable[[bytes], None]:
        def collect(raw: bytes) -> None:
            self.raw.append(raw)
            self.received.extend(self._decoder.decoder.parse_buffer(raw) or [])

        return collect

    def of_type(self, kind: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == kind]

    def texts(self) -> list[str]:
        return [str(m.text) for m in self.of_type("STATUSTEXT")]
