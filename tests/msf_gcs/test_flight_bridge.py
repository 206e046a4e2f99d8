"""``LinkTransport``: a flight loop on another thread talks to the vehicle through the service's ``VehicleLink``."""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import pytest

from msf_gcs.flight.bridge import LinkTransport
from tests.vehicle_link.fake_vehicle import FakeVehicle
from vehicle_link import TransportClosed, VehicleLink
from vehicle_link.mavlink import dialect
from vehicle_link.transport import memory_pair


@pytest.mark.timeout(30)
def test_a_loop_on_another_thread_hears_the_vehicle_and_commands_it_through_the_link() -> None:
    seen: list[str] = []
    errors: list[BaseException] = []

    async def flight_side(bridge: LinkTransport) -> None:
        await bridge.open()
        while (await bridge.recv()).get_type() != "HEARTBEAT":
            pass
        bridge.send(dialect.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))  # dropped: the link sends its own
        bridge.send(dialect.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))  # arm
        while (msg := await bridge.recv()).get_type() != "COMMAND_ACK":
            pass
        seen.append(f"ack {msg.command} {msg.result}")
        bridge.close()
        with pytest.raises(TransportClosed):
            await bridge.recv()

    def thread_main(bridge: LinkTransport) -> None:
        try:
            asyncio.run(flight_side(bridge))
        except BaseException as error:
            errors.append(error)

    async def scenario() -> Any:
        ground, vehicle_end = memory_pair()
        async with FakeVehicle(vehicle_end, heartbeat_s=0.05) as vehicle, VehicleLink(ground) as link:
            await link.wait_vehicle(timeout_s=5)
            bridge = LinkTransport(link, asyncio.get_running_loop())
            thread = threading.Thread(target=thread_main, args=(bridge,))
            thread.start()
            while thread.is_alive():
                await asyncio.sleep(0.01)
            await asyncio.sleep(0.05)
            assert link._listeners == []  # closing removed the listener
            return bridge, ground.sent, vehicle

    bridge, sent, vehicle = asyncio.run(scenario())
    assert errors == []
    assert seen == ["ack 400 0"] and vehicle.commands == [400]
    assert bridge.sent == 1 and sent.count("COMMAND_LONG") == 1
