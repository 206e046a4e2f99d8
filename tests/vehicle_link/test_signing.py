"""MAVLink 2 signing on a pymavlink link (optional per link): signed peers talk; wrong keys, unsigned do not."""

from __future__ import annotations

import asyncio

import pytest

from tests.vehicle_link.fake_vehicle import FakeVehicle
from tests.vehicle_link.scripted import items
from vehicle_link.errors import MissionTimeout, VehicleNotFound
from vehicle_link.link import VehicleLink
from vehicle_link.transfer import TransferTimings
from vehicle_link.transport import MavutilTransport, split_key

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
QUICK = TransferTimings(retry_s=0.05, inactivity_timeout_s=0.6)


async def _try_upload(ground_key: bytes | None, vehicle_key: bytes | None) -> tuple[int, int]:
    ground = MavutilTransport("udpin:127.0.0.1:0", signing_key=ground_key)  # the OS picks the port
    vehicle_end = MavutilTransport(
        f"udpout:127.0.0.1:{ground.local_port}", system_id=1, component_id=1, signing_key=vehicle_key
    )
    async with FakeVehicle(vehicle_end, heartbeat_s=0.05) as vehicle, VehicleLink(ground) as link:
        await link.wait_vehicle(timeout_s=1.0)
        await link.upload_mission(items(5), timings=QUICK)
        return len(vehicle.stored), vehicle_end.bad_data


@pytest.mark.timeout(30)
def test_signed_link_uploads() -> None:
    stored, rejected = asyncio.run(_try_upload(KEY, KEY))
    assert stored == 5 and rejected == 0


@pytest.mark.timeout(30)
def test_wrong_key_is_rejected() -> None:
    with pytest.raises(VehicleNotFound):
        asyncio.run(_try_upload(KEY, OTHER_KEY))


@pytest.mark.timeout(30)
def test_signing_vehicle_ignores_an_unsigned_ground() -> None:
    with pytest.raises(MissionTimeout):
        asyncio.run(_try_upload(None, KEY))


def test_signing_key_must_be_32_bytes() -> None:
    with pytest.raises(ValueError, match="32 bytes"):
        MavutilTransport("udpin:127.0.0.1:0", signing_key=b"short")


def test_key_in_the_url() -> None:
    assert split_key("udpin:0.0.0.0:14550") == ("udpin:0.0.0.0:14550", None)
    assert split_key(f"udpin:0.0.0.0:14550?key={KEY.hex()}") == ("udpin:0.0.0.0:14550", KEY)
    for bad in ("udpin:h:1?key=zz", "udpin:h:1?pin=" + "0" * 64, "udpin:h:1?key=" + "g" * 64):
        with pytest.raises(ValueError, match="key"):
            split_key(bad)
