"""A serial link (pymavlink ``mavserial``, pyserial) over a pseudo-terminal: the vehicle holds the pty master."""

from __future__ import annotations

import asyncio
import os
import tty
from typing import Any

import pytest

from tests.vehicle_link.fake_vehicle import FakeVehicle
from tests.vehicle_link.scripted import items
from vehicle_link.link import VehicleLink
from vehicle_link.mavlink import dialect
from vehicle_link.transport import MavutilTransport, TransportClosed


class PtyMasterTransport:
    """The vehicle's end: raw bytes on the pty master fd through the MAVLink 2 codec."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._encoder = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
        self._decoder = dialect.MAVLink(None)
        self._queue: asyncio.Queue[Any] = asyncio.Queue()
        self._attached = False
        self._closed = False

    def _readable(self) -> None:
        try:
            data = os.read(self._fd, 4096)
        except OSError:
            return
        for msg in self._decoder.parse_buffer(data) or []:
            self._queue.put_nowait(msg)

    def send(self, msg: Any) -> None:
        if not self._closed:
            os.write(self._fd, bytes(msg.pack(self._encoder)))

    async def recv(self) -> Any:
        if not self._attached:
            asyncio.get_running_loop().add_reader(self._fd, self._readable)
            self._attached = True
        msg = await self._queue.get()
        if msg is None:
            raise TransportClosed
        return msg

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self._attached:
                asyncio.get_running_loop().remove_reader(self._fd)
            self._queue.put_nowait(None)


@pytest.mark.timeout(30)
def test_link_over_a_serial_port() -> None:
    master, slave = os.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)

    async def scenario() -> int:
        ground = MavutilTransport(path, baud=115200)
        async with FakeVehicle(PtyMasterTransport(master)) as vehicle, VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=10)
            await link.upload_mission(items(30))
            assert len(await link.download_mission()) == 30
            return len(vehicle.stored)

    try:
        assert asyncio.run(scenario()) == 30
    finally:
        os.close(master)
        os.close(slave)
