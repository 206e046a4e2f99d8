"""Links: URL parsing, udpin and tcpin servers, several clients at once, optional MAVLink 2 signing per link."""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from sim.transport import parse_url

from .helpers import RunningSim, free_udp_port, scenario

KEY = bytes(range(32))


def test_parse_url() -> None:
    spec = parse_url("udpout:127.0.0.1:14550")
    assert (spec.kind, spec.host, spec.port, spec.key) == ("udpout", "127.0.0.1", 14550, None)
    assert parse_url("tcpin:0.0.0.0:0").port == 0
    assert parse_url(f"udpin:0.0.0.0:5760?key={KEY.hex()}").key == KEY
    for bad in ("udp:1.2.3.4:5", "udpout:host", "udpout:127.0.0.1:0", "tcpin:x:70000", "udpin:h:1?key=00"):
        with pytest.raises(ValueError, match=r"^--mavlink:"):
            parse_url(bad)


def _connection(url: str, **kwargs: object) -> mavutil.mavfile:
    return mavutil.mavlink_connection(url, source_system=245, source_component=190, **kwargs)


def _ack(conn: mavutil.mavfile, command: int, timeout_s: float = 5.0) -> object | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        conn.mav.command_long_send(1, 1, command, 0, 0, 0, 0, 0, 0, 0, 0)
        msg = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.3)
        if msg is not None and msg.command == command:
            return msg
    return None


def _address(sim: object, kind: str) -> int:
    for address in sim.addresses:  # type: ignore[attr-defined]
        if address.startswith(kind):
            return int(address.rsplit(":", 1)[1])
    raise AssertionError(kind)


@pytest.mark.timeout(60)
def test_udpin_and_two_tcp_clients() -> None:
    with RunningSim(scenario(), ["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"], 4.0) as sim:
        udp_port, tcp_port = _address(sim, "udpin"), _address(sim, "tcpin")
        clients = [_connection(f"udpout:127.0.0.1:{udp_port}")]
        clients += [_connection(f"tcp:127.0.0.1:{tcp_port}", autoreconnect=False) for _ in range(2)]
        try:
            clients[0].mav.heartbeat_send(6, 8, 0, 0, 0)  # udpin answers whoever talks to it
            for conn in clients:
                ack = _ack(conn, 31000)
                assert ack is not None and ack.result == 3  # UNSUPPORTED, to this very client
                heartbeat = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
                assert heartbeat is not None and heartbeat.autopilot == 12
        finally:
            for conn in clients:
                conn.close()


@pytest.mark.timeout(60)
def test_signed_link_accepts_only_signed_commands() -> None:
    port = free_udp_port()
    with RunningSim(scenario(), [f"udpout:127.0.0.1:{port}?key={KEY.hex()}"], 4.0):
        conn = _connection(f"udpin:127.0.0.1:{port}")
        try:
            heartbeat = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
            assert heartbeat is not None
            assert _ack(conn, 31000, timeout_s=2.0) is None  # unsigned: not acted upon
            conn.setup_signing(KEY, sign_outgoing=True)
            ack = _ack(conn, 31000)
            assert ack is not None and ack.result == 3
            signed = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            assert signed is not None and conn.mav.signing.goodsig_count > 0
        finally:
            conn.close()
