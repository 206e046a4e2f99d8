"""Vehicle side of the MAVLink mission protocol, as a sans-I/O state machine with PX4's timing.

Follows PX4 ``src/modules/mavlink/mavlink_mission.cpp`` and ``../shared/VEHICLE.md``:

- upload: MISSION_COUNT starts a transfer with that partner and sends MISSION_REQUEST_INT(0); a request is
  re-sent after 250 ms of silence; the transfer aborts after 5 s without anything from the partner. Items with
  the wrong seq are ignored; a repeated COUNT restarts the transfer. The stored mission is replaced only after the
  last item passed every check (atomic); a repeat of the last item re-sends the final ACK. A second partner
  mid-transfer gets MISSION_ACK ERROR; too many items NO_SPACE; COUNT 0 clears the mission.
- download: MISSION_REQUEST_LIST -> MISSION_COUNT; every MISSION_REQUEST_INT / MISSION_REQUEST is answered as
  asked, in any order and any number of times (MAVProxy pipelines and never sends the final ACK: nothing blocks).
- MISSION_CLEAR_ALL -> ACK. Only the MISSION plan type is stored; fence and rally transfers are refused.

``on_message(msg, now_s, link_id)`` and ``on_tick(now_s)`` return the messages to send; time is an argument.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mavlink

from sim import mission_items as mi
from sim.messages import WARNING, Outgoing, Peer, is_for_us, peer_of, statustext

__all__ = ["MissionProtocol"]

log = logging.getLogger(__name__)

ItemCheck = Callable[[mi.MissionItem], "tuple[int, str] | None"]
MissionCheck = Callable[[list[mi.MissionItem]], "str | None"]
_LEGACY_FRAME = {5: 0, 6: 3, 11: 10}


@dataclass(kw_only=True)
class _Upload:
    partner: Peer
    count: int
    legacy: bool = False
    items: list[mi.MissionItem] = field(default_factory=list)
    last_rx_s: float = 0.0
    last_request_s: float = 0.0


def _item_from(msg: Any) -> mi.MissionItem:
    if msg.get_type() == "MISSION_ITEM_INT":
        x, y = int(msg.x), int(msg.y)
    else:
        x = round(msg.x * 1e7) if math.isfinite(msg.x) else 2**31 - 1
        y = round(msg.y * 1e7) if math.isfinite(msg.y) else 2**31 - 1
    return mi.MissionItem(
        seq=int(msg.seq),
        frame=int(msg.frame),
        command=int(msg.command),
        current=int(msg.current),
        autocontinue=int(msg.autocontinue),
        param1=float(msg.param1),
        param2=float(msg.param2),
        param3=float(msg.param3),
        param4=float(msg.param4),
        x_dege7=x,
        y_dege7=y,
        z_m=float(msg.z),
    )


class MissionProtocol:
    """Stores the mission and runs uploads/downloads for any number of partners."""

    def __init__(
        self,
        *,
        check_item: ItemCheck,
        check_mission: MissionCheck,
        max_items: int = 1000,
        retry_s: float = 0.25,
        timeout_s: float = 5.0,
    ) -> None:
        if max_items < 1 or retry_s <= 0.0 or timeout_s <= retry_s:
            raise ValueError("max_items >= 1 and 0 < retry_s < timeout_s required")
        self._check_item = check_item
        self._check_mission = check_mission
        self.max_items = max_items
        self.retry_s = retry_s
        self.timeout_s = timeout_s
        self.items: tuple[mi.MissionItem, ...] = ()
        self.version = 0  # incremented each time a new mission is stored or cleared
        self.events: list[str] = []  # transfer events for the flight log, drained by the owner
        self._upload: _Upload | None = None
        self._done: tuple[Peer, int] | None = None  # last accepted upload: partner and count, for the re-ACK

    # -- helpers ------------------------------------------------------------------------------------------------

    def _ack(self, peer: Peer, result: int, mission_type: int = 0) -> Outgoing:
        msg = mavlink.MAVLink_mission_ack_message(peer.system, peer.component, result, mission_type)
        return Outgoing(msg=msg, link_id=peer.link_id)

    def _request(self, upload: _Upload, now_s: float) -> Outgoing:
        upload.last_request_s = now_s
        seq, peer = len(upload.items), upload.partner
        if upload.legacy:
            msg: Any = mavlink.MAVLink_mission_request_message(peer.system, peer.component, seq, 0)
        else:
            msg = mavlink.MAVLink_mission_request_int_message(peer.system, peer.component, seq, 0)
        return Outgoing(msg=msg, link_id=peer.link_id)

    def _store(self, items: list[mi.MissionItem]) -> None:
        self.items = tuple(items)
        self.version += 1

    def _refuse(self, peer: Peer, result: int, reason: str) -> list[Outgoing]:
        self.events.append(f"mission upload refused: {reason}")
        log.info("mission upload refused: %s", reason)
        return [self._ack(peer, result), Outgoing(msg=statustext(WARNING, f"Mission refused: {reason}"))]

    # -- entry points -------------------------------------------------------------------------------------------

    def on_message(self, msg: Any, now_s: float, link_id: int = 0) -> list[Outgoing]:
        """Handle one message from ``link_id``; returns the replies (non-mission messages give ``[]``)."""
        kind = msg.get_type()
        handler = self._HANDLERS.get(kind)
        if handler is None or not is_for_us(msg):
            return []
        peer = peer_of(msg, link_id)
        upload = self._upload
        if upload is not None and upload.partner == peer:
            upload.last_rx_s = now_s
        return handler(self, msg, peer, now_s)

    def on_tick(self, now_s: float) -> list[Outgoing]:
        """Re-request after ``retry_s`` of silence; abort after ``timeout_s`` without anything received."""
        upload = self._upload
        if upload is None:
            return []
        if now_s - upload.last_rx_s >= self.timeout_s:
            self._upload = None
            self.events.append("mission upload timed out")
            return [
                self._ack(upload.partner, mi.MISSION_OPERATION_CANCELLED),
                Outgoing(msg=statustext(WARNING, "Mission upload timed out")),
            ]
        if now_s - upload.last_request_s >= self.retry_s:
            return [self._request(upload, now_s)]
        return []

    # -- upload -------------------------------------------------------------------------------------------------

    def _on_count(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type, count = int(msg.mission_type), int(msg.count)
        if self._upload is not None and self._upload.partner != peer:
            return [self._ack(peer, mi.MISSION_ERROR, mission_type)]
        if mission_type != 0:
            return [self._ack(peer, mi.MISSION_UNSUPPORTED, mission_type)]
        if count > self.max_items:
            self._upload = None
            return self._refuse(peer, mi.MISSION_NO_SPACE, f"{count} items > {self.max_items}")
        if count == 0:
            self._upload = None
            self._store([])
            self._done = None
            self.events.append("mission cleared by empty upload")
            return [self._ack(peer, mi.MISSION_ACCEPTED)]
        self._upload = _Upload(partner=peer, count=count, last_rx_s=now_s)
        self.events.append(f"mission upload started: {count} items")
        return [self._request(self._upload, now_s)]

    def _on_item(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        upload = self._upload
        if upload is None or upload.partner != peer:
            done = self._done
            if upload is None and done is not None and done[0] == peer and int(msg.seq) == done[1] - 1:
                return [self._ack(peer, mi.MISSION_ACCEPTED)]  # the final ACK was lost: send it again
            return []
        if int(msg.mission_type) != 0 or int(msg.seq) != len(upload.items):
            return []
        upload.legacy = msg.get_type() == "MISSION_ITEM"
        item = _item_from(msg)
        problem = self._check_item(item)
        if problem is not None:
            self._upload = None
            return self._refuse(peer, problem[0], problem[1])
        upload.items.append(item)
        if len(upload.items) < upload.count:
            return [self._request(upload, now_s)]
        self._upload = None
        reason = self._check_mission(upload.items)
        if reason is not None:
            return self._refuse(peer, mi.MISSION_INVALID, reason)
        self._store(upload.items)
        self._done = (peer, upload.count)
        self.events.append(f"mission stored: {upload.count} items")
        return [self._ack(peer, mi.MISSION_ACCEPTED)]

    def _on_ack(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        upload = self._upload
        if upload is not None and upload.partner == peer and int(msg.type) == mi.MISSION_OPERATION_CANCELLED:
            self._upload = None
            self.events.append("mission upload cancelled by the partner")
        return []

    # -- download and clear -------------------------------------------------------------------------------------

    def _on_request_list(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type = int(msg.mission_type)
        count = len(self.items) if mission_type == 0 else 0
        reply = mavlink.MAVLink_mission_count_message(peer.system, peer.component, count, mission_type)
        return [Outgoing(msg=reply, link_id=peer.link_id)]

    def _on_request(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        seq = int(msg.seq)
        if int(msg.mission_type) != 0 or not 0 <= seq < len(self.items):
            return [self._ack(peer, mi.MISSION_INVALID_SEQUENCE, int(msg.mission_type))]
        item = self.items[seq]
        fields = (item.command, item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4)
        if msg.get_type() == "MISSION_REQUEST_INT":
            reply: Any = mavlink.MAVLink_mission_item_int_message(
                peer.system, peer.component, seq, item.frame, *fields, item.x_dege7, item.y_dege7, item.z_m, 0
            )
        else:
            frame = _LEGACY_FRAME.get(item.frame, item.frame)
            reply = mavlink.MAVLink_mission_item_message(
                peer.system, peer.component, seq, frame, *fields, item.x_dege7 * 1e-7, item.y_dege7 * 1e-7, item.z_m, 0
            )
        return [Outgoing(msg=reply, link_id=peer.link_id)]

    def _on_clear(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type = int(msg.mission_type)
        if mission_type == 0:
            self._store([])
            self._done = None
            self.events.append("mission cleared")
        return [self._ack(peer, mi.MISSION_ACCEPTED, mission_type)]

    _HANDLERS: ClassVar[dict[str, Callable[[MissionProtocol, Any, Peer, float], list[Outgoing]]]] = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_ACK": _on_ack,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_CLEAR_ALL": _on_clear,
    }
