"""The server keeps an idle keep-alive connection open longer than clients' own expiry (httpx: 5 s)."""

from __future__ import annotations

import socket
import time
from typing import Any

from msf_gcs.api.server import KEEP_ALIVE_S, ServiceThread


async def _ok(scope: dict[str, Any], receive: Any, send: Any) -> None:
    if scope["type"] == "lifespan":
        while (await receive())["type"] != "lifespan.shutdown":
            await send({"type": "lifespan.startup.complete"})
        await send({"type": "lifespan.shutdown.complete"})
        return
    await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"2")]})
    await send({"type": "http.response.body", "body": b"ok"})


def _get(sock: socket.socket) -> bytes:
    sock.sendall(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")
    data = b""
    while not data.endswith(b"ok"):
        chunk = sock.recv(4096)
        assert chunk, "the server closed the connection"
        data += chunk
    return data


def test_an_idle_connection_outlives_a_five_second_client_expiry() -> None:
    assert KEEP_ALIVE_S > 5
    with ServiceThread(_ok) as base:
        host, port = base.removeprefix("http://").split(":")
        with socket.create_connection((host, int(port)), timeout=10) as sock:
            assert _get(sock).startswith(b"HTTP/1.1 200")
            time.sleep(5.5)
            assert _get(sock).startswith(b"HTTP/1.1 200")  # the same connection, reused after 5.5 s idle
