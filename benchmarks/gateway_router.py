"""The gateway's router: throughput of the sans-I/O core, and the latency a gateway adds on loopback (run manually).

    .venv/bin/python -m benchmarks.gateway_router                   # both, about 40 s
    .venv/bin/python -m benchmarks.gateway_router --frames 200000 --latency-s 20

Throughput: one core, three channels (a vehicle and two GCSs), a realistic mix (telemetry from the vehicle:
ATTITUDE, GLOBAL_POSITION_INT, HEARTBEAT, broadcast; commands and pings from the GCSs, addressed), every frame
parsed, CRC-checked, deduplicated and routed; target >= 20 000 frames/s.

Latency: a sender thread sends PING frames at ``--rate`` per second through the gateway's ``udpin`` GCS endpoint
to a receiver on the vehicle endpoint, each stamped with ``time.perf_counter_ns``; the same run straight from
sender to receiver (no gateway) is the baseline. Added latency = through-gateway minus direct, per percentile;
target p99 <= 2 ms at 1 000 frames/s. On a loaded machine the socket measurement is dominated by scheduling (three
processes share the cores with everything else), so the gateway's own part is also measured in-process: the time
from a datagram into the gateway to its bytes handed to the destination socket. Prints one JSON line each.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import socket
import statistics
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from msf_gcs.gateway import Gateway, GatewaySettings
from planners import load_scenario
from tests.conftest import SCENARIOS
from tests.vehicle_link.mav_nodes import Node
from vehicle_link import ChannelOptions, Role, Router


def throughput(frames: int) -> dict[str, Any]:
    router = Router()
    router.add_channel("vehicle", ChannelOptions(role=Role.VEHICLE))
    router.add_channel("gcs-a", ChannelOptions(role=Role.GCS))
    router.add_channel("gcs-b", ChannelOptions(role=Role.GCS))
    vehicle, qgc, mavsdk = Node(1, 1), Node(255, 190), Node(245, 190)
    stream: list[tuple[str, bytes]] = []
    for i in range(frames):
        kind = i % 10
        if kind < 4:
            stream.append(("vehicle", vehicle.frame("attitude", i, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03)))
        elif kind < 7:
            stream.append(
                ("vehicle", vehicle.frame("global_position_int", i, 473977420, 85455940, 488000, 5000, 1, 2, 3, 9000))
            )
        elif kind == 7:
            stream.append(("vehicle", vehicle.heartbeat(autopilot=True)))
        elif kind == 8:
            stream.append(("gcs-a", qgc.frame("command_long", 1, 1, 512, 0, 33, 0, 0, 0, 0, 0, 0)))
        else:
            stream.append(("gcs-b", mavsdk.ping(i, (1, 1), i)))
    started = time.perf_counter()
    sent = 0
    for index, (channel, raw) in enumerate(stream):
        sent += len(router.on_frame(channel, raw, index * 1e-4))
    seconds = time.perf_counter() - started
    return {"measure": "router_throughput", "frames": frames, "seconds": round(seconds, 3),
            "frames_per_s": round(frames / seconds), "forwarded": sent, "channels": 3}  # fmt: skip


def _receive(sock: socket.socket, count: int, idle_s: float) -> list[float]:
    """Latencies (ms) of the PINGs arriving on ``sock`` until ``count`` or ``idle_s`` of silence."""
    decoder = mavlink.MAVLink(None)
    sock.settimeout(idle_s)
    out: list[float] = []
    while len(out) < count:
        try:
            data = sock.recv(2048)
        except TimeoutError:
            break
        now = time.perf_counter_ns()  # CLOCK_MONOTONIC: one clock for every process on the machine
        out.extend((now - m.time_usec) / 1e6 for m in decoder.parse_buffer(data) or [] if m.get_type() == "PING")
    return out


def _sender(port: int, rate: float, seconds: float) -> None:
    """Runs in its own process (no GIL shared with the gateway or the receiver)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    node = Node(255, 190)
    period = 1.0 / rate
    start = time.perf_counter()
    for i in range(int(rate * seconds)):
        while (wait := start + i * period - time.perf_counter()) > 0:
            time.sleep(min(wait, 0.0002))
        sock.sendto(node.ping(i, (1, 1), time.perf_counter_ns()), ("127.0.0.1", port))
    sock.close()


def _receiver(port_queue: Any, result_queue: Any, count: int, announce: bool) -> None:
    """Runs in its own process: binds, reports its port, optionally speaks first as the vehicle, then measures."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sock.bind(("127.0.0.1", 0))
    port_queue.put(sock.getsockname()[1])
    if announce:  # a vehicle that keeps speaking (1 Hz heartbeats), so the gateway keeps its udpin peer
        gateway_port = port_queue_get(port_queue)
        vehicle, stop = Node(1, 1), threading.Event()

        def beat() -> None:
            while not stop.is_set():
                sock.sendto(vehicle.heartbeat(autopilot=True), ("127.0.0.1", gateway_port))
                stop.wait(1.0)

        threading.Thread(target=beat, daemon=True).start()
    result_queue.put(_receive(sock, count, idle_s=3.0))
    if announce:
        stop.set()
    sock.close()


def port_queue_get(queue: Any) -> int:
    while True:
        value = queue.get()
        if isinstance(value, tuple) and value[0] == "gateway":
            return int(value[1])
        queue.put(value)
        time.sleep(0.01)


def _percentiles(values: list[float], expected: int) -> dict[str, float]:
    ordered = sorted(values)
    pick = lambda q: ordered[min(len(ordered) - 1, int(q * len(ordered)))]  # noqa: E731
    return {"p50_ms": round(pick(0.5), 3), "p99_ms": round(pick(0.99), 3), "max_ms": round(ordered[-1], 3),
            "mean_ms": round(statistics.fmean(ordered), 3), "received": len(ordered), "sent": expected}  # fmt: skip


def _direct(rate: float, seconds: float) -> dict[str, float]:
    ctx = multiprocessing.get_context("spawn")
    ports, results = ctx.Queue(), ctx.Queue()
    count = int(rate * seconds)
    receiver = ctx.Process(target=_receiver, args=(ports, results, count, False))
    receiver.start()
    port = ports.get()
    sender = ctx.Process(target=_sender, args=(port, rate, seconds))
    sender.start()
    sender.join()
    values = results.get()
    receiver.join()
    return _percentiles(values, count)


async def _through_gateway(rate: float, seconds: float) -> dict[str, float]:
    scenario = load_scenario(SCENARIOS / "paper-map1.json")
    settings = GatewaySettings(vehicle_url="udpin:127.0.0.1:0", gcs_urls=("udpin:127.0.0.1:0",), scenario=scenario,
                               mission="pass", warm_planner=False)  # fmt: skip
    ctx = multiprocessing.get_context("spawn")
    ports, results = ctx.Queue(), ctx.Queue()
    count = int(rate * seconds)
    with ThreadPoolExecutor(1) as executor:
        async with Gateway(settings, executor) as gateway:
            receiver = ctx.Process(target=_receiver, args=(ports, results, count, True))
            receiver.start()
            await asyncio.to_thread(ports.get)
            ports.put(("gateway", gateway.vehicle_endpoint.local_port))
            while "vehicle:127.0.0.1" not in " ".join(gateway.router.channels) or not gateway.router.routes(
                next(c for c in gateway.router.channels if c.startswith("vehicle:"))
            ):
                await asyncio.sleep(0.05)
            sender = ctx.Process(target=_sender, args=(gateway.gcs_endpoints[0].local_port, rate, seconds))
            sender.start()
            await asyncio.to_thread(sender.join)
            values = await asyncio.to_thread(results.get)
            await asyncio.to_thread(receiver.join)
    return _percentiles(values, count)


def processing(frames: int) -> dict[str, Any]:
    """CPU time the gateway spends on one datagram, socket to socket (``on_bytes`` into the router and out to the
    destination endpoint's ``send``), measured in-process: the part of the added latency the gateway owns."""

    async def run() -> list[float]:
        scenario = load_scenario(SCENARIOS / "paper-map1.json")
        settings = GatewaySettings(vehicle_url="udpin:127.0.0.1:0", gcs_urls=("udpin:127.0.0.1:0",),
                                   scenario=scenario, mission="pass", warm_planner=False)  # fmt: skip
        with ThreadPoolExecutor(1) as executor:
            gateway = Gateway(settings, executor)
            gateway.link_factory(settings.vehicle_url, settings.link)
            sent: list[bytes] = []
            for endpoint in (gateway.vehicle_endpoint, *gateway.gcs_endpoints):
                endpoint.send = lambda _channel, raw: sent.append(raw)  # type: ignore[method-assign]
            gateway.open_channel("vehicle", gateway.vehicle_endpoint)
            gateway.open_channel("gcs", gateway.gcs_endpoints[0])
            gateway.on_bytes("vehicle", Node(1, 1).heartbeat(autopilot=True), datagram=True)
            node = Node(255, 190)
            pings = [node.ping(i, (1, 1), i) for i in range(frames)]
            times = []
            for raw in pings:
                start = time.perf_counter_ns()
                gateway.on_bytes("gcs", raw, datagram=True)
                times.append((time.perf_counter_ns() - start) / 1e6)
            await gateway.link.close()
            assert len(sent) >= frames, (len(sent), {c: gateway.router.counters(c) for c in gateway.router.channels})
            return times

    times = asyncio.run(run())
    stats = _percentiles(times, frames)
    return {"measure": "gateway_processing", **{k.replace("_ms", "_us"): round(v * 1000, 1) if k.endswith("_ms") else v
                                                for k, v in stats.items()}}  # fmt: skip


def latency(rate: float, seconds: float) -> dict[str, Any]:
    direct = _direct(rate, seconds)
    routed = asyncio.run(_through_gateway(rate, seconds))
    added = {k.replace("_ms", "_added_ms"): round(routed[k] - direct[k], 3) for k in ("p50_ms", "p99_ms")}
    return {"measure": "gateway_latency", "rate_hz": rate, "seconds": seconds, "direct": direct, "gateway": routed,
            **added}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--latency-s", type=float, default=15.0)
    args = parser.parse_args()
    print(json.dumps(throughput(args.frames)), flush=True)
    print(json.dumps(processing(min(args.frames, 20_000))), flush=True)
    print(json.dumps(latency(args.rate, args.latency_s)), flush=True)


if __name__ == "__main__":
    main()
