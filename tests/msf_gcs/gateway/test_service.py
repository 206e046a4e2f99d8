"""The gateway as a component: the link-factory seam of ``msf-gcs serve``, endpoints and their channels."""

from __future__ import annotations

import asyncio
import socket
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from msf_gcs.gateway import Gateway, GatewaySettings, parse_endpoint
from planners import load_scenario
from tests.conftest import SCENARIOS
from tests.vehicle_link.mav_nodes import Node
from vehicle_link import LinkConfig, Role, TransferTimings

SCENARIO = load_scenario(SCENARIOS / "paper-map1.json")


def settings(**kwargs: object) -> GatewaySettings:
    values: dict[str, object] = {"vehicle_url": "udpin:127.0.0.1:0", "gcs_urls": ("udpin:127.0.0.1:0",),
                                 "scenario": SCENARIO, "warm_planner": False}  # fmt: skip
    values.update(kwargs)
    return GatewaySettings(**values)  # type: ignore[arg-type]


def test_the_link_factory_attaches_the_services_own_link_to_the_router() -> None:
    with ThreadPoolExecutor(1) as executor:
        gateway = Gateway(settings(), executor)
        config = LinkConfig(system_id=246, component_id=195, transfer=TransferTimings(retry_s=0.1))
        link = gateway.link_factory("udpin:127.0.0.1:0", config)
        assert gateway.link_factory("udpin:127.0.0.1:0", config) is link and link.config is config
        assert gateway.router.role("link") is Role.SERVICE and gateway.broker is not None
        with pytest.raises(ValueError, match="serves the vehicle"):
            gateway.link_factory("udpin:127.0.0.1:9", config)


def test_pass_mode_is_a_plain_router_and_bad_settings_are_refused() -> None:
    with ThreadPoolExecutor(1) as executor:
        gateway = Gateway(settings(mission="pass"), executor)
        gateway.link_factory("udpin:127.0.0.1:0", LinkConfig())
        assert gateway.broker is None and "broker" not in gateway.router.channels
    with pytest.raises(ValueError, match="mission"):
        settings(mission="maybe")
    with pytest.raises(ValueError, match="gcs_urls"):
        settings(gcs_urls=())
    with pytest.raises(ValueError, match="scenario"):
        settings(scenario=None)
    assert settings(scenario=None, mission="pass").scenario is None
    with pytest.raises(ValueError, match="udpin:, udpout:, tcpin: or tcp:"):
        parse_endpoint("/dev/ttyUSB0")


def test_a_udp_peer_gets_its_own_channel_which_expires_when_silent() -> None:
    async def main() -> None:
        with ThreadPoolExecutor(1) as executor:
            gateway = Gateway(settings(udp_idle_s=0.3), executor)
            async with gateway:
                port = gateway.gcs_endpoints[0].local_port
                peers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
                for peer, node in zip(peers, (Node(255, 190), Node(245, 190)), strict=True):
                    peer.sendto(node.heartbeat(), ("127.0.0.1", port))
                await asyncio.sleep(0.2)
                gcs = [c for c in gateway.router.channels if c.startswith("gcs0:")]
                assert len(gcs) == 2 and {a for c in gcs for a in gateway.router.routes(c)} == {(255, 190), (245, 190)}
                await asyncio.sleep(1.5)  # housekeeping runs once a second
                assert [c for c in gateway.router.channels if c.startswith("gcs0:")] == []
                for peer in peers:
                    peer.close()

    asyncio.run(main())


def test_a_tcp_client_is_a_channel_until_it_disconnects() -> None:
    async def main() -> None:
        with ThreadPoolExecutor(1) as executor:
            async with Gateway(settings(gcs_urls=("tcpin:127.0.0.1:0",)), executor) as gateway:
                port = gateway.gcs_endpoints[0].local_port
                _reader, writer = await asyncio.open_connection("127.0.0.1", port)
                writer.write(Node(255, 190).heartbeat())
                await writer.drain()
                await asyncio.sleep(0.2)
                assert any(c.startswith("gcs0:") for c in gateway.router.channels)
                writer.close()
                await writer.wait_closed()
                await asyncio.sleep(0.2)
                assert not any(c.startswith("gcs0:") for c in gateway.router.channels)

    asyncio.run(main())


def test_a_keyed_gcs_endpoint_accepts_only_signed_frames_and_signs_what_it_sends() -> None:
    key = bytes(range(32))

    async def main() -> None:
        with ThreadPoolExecutor(1) as executor:
            gcs_url = f"udpin:127.0.0.1:0?key={key.hex()}"
            async with Gateway(settings(gcs_urls=(gcs_url,), mission="pass"), executor) as gateway:
                vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                vehicle.bind(("127.0.0.1", 0))
                vehicle.settimeout(2.0)
                vehicle_port = gateway.vehicle_endpoint.local_port
                vehicle.sendto(Node(1, 1).heartbeat(autopilot=True), ("127.0.0.1", vehicle_port))
                gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                gcs.settimeout(2.0)
                gcs_port = gateway.gcs_endpoints[0].local_port
                signer = Node(255, 190, key=key)
                signer.mav.signing.timestamp = int((time.time() - 1_420_070_400) * 1e5)
                gcs.sendto(Node(255, 190).ping(0, (1, 1)), ("127.0.0.1", gcs_port))  # unsigned: dropped
                signed_ping = signer.ping(1, (1, 1))
                gcs.sendto(signed_ping, ("127.0.0.1", gcs_port))
                await asyncio.sleep(0.2)
                arrived = [await asyncio.to_thread(vehicle.recv, 2048) for _ in range(2)]  # our heartbeat, the ping
                assert signed_ping in arrived  # forwarded byte for byte, signature and all
                [channel] = [c for c in gateway.router.channels if c.startswith("gcs0:")]
                assert gateway.router.counters(channel).unsigned == 1
                vehicle.sendto(Node(1, 1).frame("heartbeat", 2, 12, 0, 0, 4, 3), ("127.0.0.1", vehicle_port))
                checker = Node(0, 0)
                checker.decoder.signing.secret_key = key
                checker.decoder.signing.timestamp = signer.mav.signing.timestamp
                heard = []
                for _ in range(4):
                    data = await asyncio.to_thread(gcs.recv, 2048)
                    heard += checker.decoder.parse_buffer(data) or []  # raises on an unsigned or forged frame
                assert {m.get_srcSystem() for m in heard} >= {1} and all(m.get_signed() for m in heard)
                vehicle.close()
                gcs.close()

    asyncio.run(main())
