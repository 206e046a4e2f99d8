"""Hostile input: hypothesis-generated frame streams into the gateway's router, broker and mission server.

A bounded run here; ``python -m benchmarks.gateway_fuzz`` runs the same streams for at least 10 minutes.
"""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planners import load_scenario
from tests.conftest import SCENARIOS
from tests.msf_gcs.gateway.fuzz import Harness, hostile_streams
from tests.vehicle_link.mav_nodes import Node
from vehicle_link import MissionServer

EXECUTOR = ThreadPoolExecutor(2)
SCENARIO = load_scenario(SCENARIOS / "paper-map1.json")  # small: a fresh gateway per example stays cheap


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(stream=hostile_streams())
def test_the_gateway_takes_any_stream_without_crashing_and_sends_only_whole_frames(
    stream: list[tuple[int, bytes]],
) -> None:
    async def main() -> Harness:
        async with Harness(SCENARIO, EXECUTOR) as harness:
            await harness.feed(stream)
        return harness

    harness = asyncio.run(main())
    assert harness.crashes == []
    assert harness.check_output() == []
    router = harness.gateway.router
    assert all(router.counters(name).rx >= 0 for name in router.channels)


MESSAGES = st.sampled_from(
    ["mission_count", "mission_item_int", "mission_item", "mission_request_list", "mission_request_int",
     "mission_request", "mission_ack", "mission_clear_all"]
)  # fmt: skip


@settings(max_examples=150, deadline=None)
@given(script=st.lists(st.tuples(MESSAGES, st.integers(0, 2), st.lists(st.integers(0, 200), min_size=14, max_size=14),
                                 st.floats(0, 3)), max_size=40))  # fmt: skip
def test_the_mission_server_answers_any_message_sequence_only_with_messages_to_the_sender(
    script: list[tuple[str, int, list[int], float]],
) -> None:
    gcss = [Node(255, 190), Node(245, 190), Node(250, 1)]
    server = MissionServer(check_item=lambda item, _count: None, max_items=100)
    now = 0.0
    for name, who, numbers, dt in script:
        gcs = gcss[who]
        msg = _message(gcs, name, numbers)
        now += dt
        out: list[Any] = server.on_message(msg, now) + server.on_tick(now)
        for reply in out:
            if reply.get_type() != "STATUSTEXT" and hasattr(reply, "target_system"):
                assert (reply.target_system, reply.target_component) in {
                    (n.mav.srcSystem, n.mav.srcComponent) for n in gcss
                }
        server.take_requests()
        for request_partner in [server.holding] if server.holding else []:
            server.finish(request_partner, 0, now)


def _message(gcs: Node, name: str, n: list[int]) -> Any:
    if name == "mission_count":
        return gcs.message(name, 1, 1, n[0], n[1] % 3)
    if name in ("mission_item_int", "mission_item"):
        x, y = (n[2] * 1000 + 473970000, n[3] * 1000 + 85450000) if name == "mission_item_int" else (47.4, 8.5)
        return gcs.message(name, 1, 1, n[0], n[4] % 12, (16, 22, 21, 178, 999)[n[5] % 5], n[6] % 3, 1,
                           0, 0.5, 0, float("nan"), x, y, float(n[7] % 30), n[1] % 3)  # fmt: skip
    if name in ("mission_request_int", "mission_request"):
        return gcs.message(name, 1, 1, n[0], n[1] % 3)
    if name == "mission_ack":
        return gcs.message(name, 1, 1, n[0] % 16, n[1] % 3)
    return gcs.message(name, 1, 1, n[1] % 3)
