"""Router properties over random channel sets and frame streams (hypothesis): P1, P2, P3, P4 hold for every frame."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vehicle_link.mav_nodes import Node
from vehicle_link.frames import parse_frame
from vehicle_link.router import ChannelOptions, Role, Router, RouterConfig

ROLES = st.sampled_from([Role.GCS, Role.VEHICLE, Role.SERVICE])


@st.composite
def networks(draw: st.DrawFn) -> tuple[list[Role], list[tuple[int, int, int]]]:
    """Channel roles and nodes (system, component, home channel); every address lives on one channel."""
    roles = draw(st.lists(ROLES, min_size=2, max_size=5))
    addresses = draw(
        st.lists(st.tuples(st.integers(1, 4), st.sampled_from([1, 190, 195])), min_size=2, max_size=8, unique=True)
    )
    nodes = [(s, c, draw(st.integers(0, len(roles) - 1))) for s, c in addresses]
    return roles, nodes


@settings(max_examples=150, deadline=None)
@given(
    network=networks(),
    script=st.lists(st.tuples(st.integers(0, 7), st.integers(-1, 7), st.booleans()), min_size=1, max_size=60),
)
def test_every_frame_follows_p1_to_p4(
    network: tuple[list[Role], list[tuple[int, int, int]]], script: list[tuple[int, int, bool]]
) -> None:
    roles, nodes = network
    r = Router(RouterConfig(dedup_window_s=0.0))
    names = [f"ch{i}" for i in range(len(roles))]
    for name, role in zip(names, roles, strict=True):
        r.add_channel(name, ChannelOptions(role=role))
    senders = [Node(s, c) for s, c, _ in nodes]
    for step, (who, to, heartbeat) in enumerate(script):
        index = who % len(nodes)
        system, component, home = nodes[index]
        source = names[home]
        if heartbeat or to < 0:
            raw, target = senders[index].heartbeat(autopilot=r.role(source) is Role.VEHICLE), (0, 0)
        else:
            ts, tc, _ = nodes[to % len(nodes)]
            target = (ts, tc if step % 3 else 0)
            raw = senders[index].ping(step, target)
        routes_before = {n: r.routes(n) for n in names}
        spoofing = r.role(source) is Role.GCS and system in r.vehicle_systems
        out = r.on_frame(source, raw, step * 0.01)
        got = sorted(n for n, _ in out)
        assert all(data == raw for _, data in out)  # P4: bytes unchanged
        assert source not in got  # P1
        if (system, component) in {a for n in names if n != source for a in routes_before[n]}:
            continue  # the address lives elsewhere too (a node moved channel: not in this model)
        expected = []
        for n in names:
            if n == source or (system, component) in routes_before[n]:
                continue
            if target[0] == 0:
                expected.append(n)  # P2
            elif target[1] == 0 and any(a[0] == target[0] for a in routes_before[n]):
                expected.append(n)  # P3, whole system
            elif target in routes_before[n]:
                expected.append(n)  # P3
        if spoofing:
            expected = []
        assert got == sorted(expected)


@settings(max_examples=200, deadline=None)
@given(chunks=st.lists(st.binary(max_size=300), max_size=20), datagram=st.booleans())
def test_random_bytes_never_crash_and_only_whole_checked_frames_come_out(chunks: list[bytes], datagram: bool) -> None:
    r = Router()
    r.add_channel("gcs", ChannelOptions(role=Role.GCS))
    r.add_channel("vehicle", ChannelOptions(role=Role.VEHICLE))
    r.on_frame("vehicle", Node(1, 1).heartbeat(autopilot=True), 0.0)
    good = Node(255, 190).heartbeat()
    stream = b""
    for i, chunk in enumerate(chunks):
        data = chunk + good if i % 2 else chunk
        stream += data
        for name, raw in r.on_bytes("gcs", data, i * 0.001, datagram=datagram):
            assert name == "vehicle"
            assert parse_frame(raw) is not None
            assert raw in stream
