"""Shared plumbing for the simulator's sans-I/O machines: outgoing envelopes, senders, STATUSTEXT.

Messages are pymavlink MAVLink 2 ``common`` message objects; the I/O loop packs them per link.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["COMPONENT_ID", "SYSTEM_ID", "Outgoing", "Peer", "is_for_us", "peer_of", "statustext"]

SYSTEM_ID = 1
COMPONENT_ID = 1

# MAV_SEVERITY
EMERGENCY = 0
CRITICAL = 2
ERROR = 3
WARNING = 4
NOTICE = 5
INFO = 6


@dataclass(frozen=True, kw_only=True)
class Outgoing:
    """A message to send: on one link (``link_id``) or, with ``link_id=None``, on every link."""

    msg: Any
    link_id: int | None = None


@dataclass(frozen=True, kw_only=True)
class Peer:
    """Who sent a message: MAVLink system and component ids and the link it arrived on."""

    system: int
    component: int
    link_id: int


def peer_of(msg: Any, link_id: int) -> Peer:
    return Peer(system=int(msg.get_srcSystem()), component=int(msg.get_srcComponent()), link_id=link_id)


def is_for_us(msg: Any) -> bool:
    """Whether a targeted message is addressed to this vehicle (or broadcast)."""
    system = getattr(msg, "target_system", 0)
    component = getattr(msg, "target_component", 0)
    return system in (0, SYSTEM_ID) and component in (0, COMPONENT_ID)


def statustext(severity: int, text: str) -> Any:
    """A STATUSTEXT (truncated to the field's 50 bytes)."""
    return mavlink.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50], 0, 0)
