"""Helpers for scripting a vehicle message by message: real MAVLink packing, so headers carry the sender ids."""

from __future__ import annotations

from typing import Any

from vehicle_link.mavlink import dialect
from vehicle_link.mission_item import MissionItem
from vehicle_link.transfer import Peer

PEER = Peer(own_system=245, own_component=190, target_system=1, target_component=1)


def wire(msg: Any, system_id: int = 1, component_id: int = 1) -> Any:
    """``msg`` as received from ``system_id``/``component_id`` after a trip through the MAVLink 2 codec."""
    encoder = dialect.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    decoder = dialect.MAVLink(None)
    return decoder.decode(bytearray(msg.pack(encoder)))


def request(seq: int, mission_type: int = 0, legacy: bool = False) -> Any:
    cls = dialect.MAVLink_mission_request_message if legacy else dialect.MAVLink_mission_request_int_message
    return wire(cls(245, 190, seq, mission_type))


def ack(result: int = 0, mission_type: int = 0, target: tuple[int, int] = (245, 190)) -> Any:
    return wire(dialect.MAVLink_mission_ack_message(target[0], target[1], result, mission_type))


def count(n: int, mission_type: int = 0) -> Any:
    return wire(dialect.MAVLink_mission_count_message(245, 190, n, mission_type))


def item_msg(seq: int, mission_type: int = 0) -> Any:
    item = make_item(seq, mission_type)
    return wire(
        dialect.MAVLink_mission_item_int_message(
            245, 190, item.seq, item.frame, item.command, 0, 1, 0.0, 2.0, 0.0, 0.0, item.x_dege7, item.y_dege7,
            item.z_m, mission_type,
        )
    )  # fmt: skip


def make_item(seq: int, mission_type: int = 0) -> MissionItem:
    return MissionItem(
        seq=seq,
        frame=3,
        command=16,
        param2=2.0,
        x_dege7=473977420 + seq,
        y_dege7=85455940 - seq,
        z_m=10.0 + seq,
        mission_type=mission_type,
    )


def items(n: int, mission_type: int = 0) -> list[MissionItem]:
    return [make_item(i, mission_type) for i in range(n)]


def kinds(messages: list[Any]) -> list[str]:
    return [m.get_type() for m in messages]


def unrelated() -> list[Any]:
    """Messages a transfer must ignore: other types, other senders, other mission types, other addressees."""
    return [
        wire(dialect.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3)),
        wire(dialect.MAVLink_mission_request_int_message(245, 190, 0, 0), system_id=7),
        wire(dialect.MAVLink_mission_request_int_message(245, 190, 0, 0), component_id=99),
        wire(dialect.MAVLink_mission_request_int_message(245, 190, 0, 2)),
        wire(dialect.MAVLink_mission_request_int_message(255, 190, 0, 0)),
        wire(dialect.MAVLink_mission_ack_message(245, 190, 0, 1)),
        wire(dialect.MAVLink_mission_ack_message(255, 0, 4, 0)),
        wire(dialect.MAVLink_mission_count_message(245, 190, 3, 1)),
        wire(dialect.MAVLink_statustext_message(6, b"hello")),
    ]
