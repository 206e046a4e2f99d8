"""The gateway as a component: the link-factory seam of ``msf-gcs serve``, endpoints and their channels."""

from __future__ import annotations

import asyncio
import socket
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
    with pytest.raises(ValueError, match="udpin:, udpout:, tcpin: or tcp:"):
        parse_endpoint("/dev/ttyUSB0")


def test_a_udp_peer_gets_its_own_channel_which_expires_when_silent() -> None:
    async def main() -> None:
        with ThreadPoolExecutor(1) as executor:
            gateway = Gateway(settings(udp_idle_s=10.0), executor)
            async with gateway:
                gateway.gcs_endpoints[0].idle_s = 0.3  # type: ignore[attr-defined]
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
