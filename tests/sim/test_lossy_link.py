"""A mission upload and a download through a lossy UDP relay (drops, duplicates, reorders both ways): the
vehicle's re-requests and re-ACKs let a persistent ground side finish, every item stored once and in order."""

from __future__ import annotations

import math
import random
import socket
import struct
import threading
import time
from typing import Any

import pytest

from sim.frames import Frames

from .helpers import Client, RunningSim, free_udp_port, scenario


class LossyRelay:
    """Forwards datagrams between the simulator (which sends to ``port``) and a client on ``client_port``."""

    def __init__(self, client_port: int, loss: float, seed: int) -> None:
        self.rng = random.Random(seed)
        self.loss = loss
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", 0))
        self.port = self.vehicle_side.getsockname()[1]
        self.client_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.client_side.bind(("127.0.0.1", 0))
        self.client_address = ("127.0.0.1", client_port)
        self.vehicle_address: Any = None
        self.dropped = self.passed = 0
        self._held: dict[int, bytes | None] = {0: None, 1: None}
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._pump, args=(d,), daemon=True) for d in (0, 1)]

    def _forward(self, direction: int, data: bytes) -> None:
        out, to = (
            (self.client_side, self.client_address) if direction == 0 else (self.vehicle_side, self.vehicle_address)
        )
        if to is None or self.rng.random() < self.loss:
            self.dropped += 1
            return
        self.passed += 1
        if self.rng.random() < 0.1:  # reorder: hold this one back until the next datagram
            self._held[direction], data = data, self._held[direction] or b""
        copies = 2 if self.rng.random() < 0.05 else 1
        for _ in range(copies):
            if data:
                out.sendto(data, to)

    def _pump(self, direction: int) -> None:
        sock = self.vehicle_side if direction == 0 else self.client_side
        sock.settimeout(0.05)
        while not self._stop.is_set():
            try:
                data, address = sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            if direction == 0:
                self.vehicle_address = address
            self._forward(direction, data)

    def __enter__(self) -> LossyRelay:
        for thread in self._threads:
            thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=5)
        self.vehicle_side.close()
        self.client_side.close()


def _upload(client: Client, items: list[tuple[int, int, float]], deadline_s: float) -> None:
    """A persistent uploader: repeat COUNT until the first request, answer every request, repeat the last item
    until the ACK, give up only after ``deadline_s``."""
    mav = client.conn.mav
    end = time.monotonic() + deadline_s
    started = False
    last_sent = -1
    while time.monotonic() < end:
        if not started:
            mav.mission_count_send(1, 1, len(items), 0)
        elif last_sent == len(items) - 1:
            _send_item(client, len(items) - 1, items)
        msg = client.conn.recv_match(
            type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=0.3
        )
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == 0, f"upload refused: {msg}"
            return
        started = True
        if 0 <= msg.seq < len(items):
            _send_item(client, msg.seq, items)
            last_sent = max(last_sent, msg.seq)
    raise TimeoutError("upload did not finish")


def _send_item(client: Client, seq: int, items: list[tuple[int, int, float]]) -> None:
    lat, lon, z = items[seq]
    client.conn.mav.mission_item_int_send(1, 1, seq, 3, 16, int(seq == 0), 1, 0, 0.5, 0, math.nan, lat, lon, z, 0)


def _download(client: Client, count: int, deadline_s: float) -> list[tuple[int, int, float]]:
    got: dict[int, tuple[int, int, float]] = {}
    end = time.monotonic() + deadline_s
    while len(got) < count and time.monotonic() < end:
        for seq in [s for s in range(count) if s not in got][:5]:
            client.conn.mav.mission_request_int_send(1, 1, seq, 0)
        stop = time.monotonic() + 0.3
        while time.monotonic() < stop:
            msg = client.conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=0.05)
            if msg is not None:
                got[msg.seq] = (msg.x, msg.y, msg.z)
    return [got[s] for s in sorted(got)]


@pytest.mark.timeout(120)
def test_upload_and_download_survive_a_lossy_relay() -> None:
    sc = scenario("paper-map1")
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    items = []
    for k in range(40):  # a gentle straight climb east, 0.4 m apart
        lat, lon, _ = frames.enu_to_geodetic((1.0 + 0.4 * k, 1.5, 0.0))
        z = struct.unpack("<f", struct.pack("<f", 3.0 + 0.02 * k))[0]  # as a float32 field carries it
        items.append((round(lat * 1e7), round(lon * 1e7), z))
    client_port = free_udp_port()
    relay = LossyRelay(client_port, loss=0.2, seed=7)
    with relay, RunningSim(sc, [f"udpout:127.0.0.1:{relay.port}"], 2.0) as sim:
        client = Client(client_port)
        try:
            client.recv("HEARTBEAT", timeout_s=10)
            _upload(client, items, deadline_s=60.0)
            assert [(i.x_dege7, i.y_dege7, i.z_m) for i in sim.autopilot.protocol.items] == items
            assert sim.autopilot.protocol.version == 1  # stored exactly once
            assert _download(client, len(items), deadline_s=40.0) == items
        finally:
            client.close()
    assert relay.dropped > 20 and relay.passed > 100
