"""Vehicle side of the MAVLink mission protocol, as a sans-I/O state machine with PX4's timing.

Follows PX4 ``src/modules/mavlink/mavlink_mission.cpp`` and ``../shared/VEHICLE.md``:

- upload: MISSION_COUNT starts a transfer with that partner and sends MISSION_REQUEST_INT(0); a request is
  re-sent after 250 ms of silence; the transfer aborts after 5 s without anything from the partner. Items with
  the wrong seq are ignored; a repeated COUNT restarts the transfer. The stored mission is replaced only after the
  last item passed every check (atomic); a repeat of the last item re-sends the final ACK. A second partner
  mid-transfer gets MISSION_ACK ERROR; too many items NO_SPACE; COUNT 0 clears the mission.
- download: MISSION_REQUEST_LIST -> MISSION_COUNT; every MISSION_REQUEST_INT / MISSION_REQUEST is answered as
  asked, in any order and any number of times (MAVProxy pipelines and never sends the final ACK: nothing blocks).
- MISSION_CLEAR_ALL -> ACK, per mission type (255 clears all).
- Three plan types, each stored on its own with its own checks (per item, then the whole plan): MISSION (0),
  and FENCE (1) and RALLY (2) when the owner passes checks for them (``plan_checks``); other types (or types
  without checks) are answered MAV_MISSION_UNSUPPORTED. Every ACK, COUNT and item carries its mission type.

``on_message(msg, now_s, link_id)`` and ``on_tick(now_s)`` return the messages to send; time is an argument.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mavlink

from sim import mission_items as mi
from sim.messages import WARNING, Outgoing, Peer, is_for_us, peer_of, statustext

__all__ = ["FENCE", "MISSION", "RALLY", "MissionProtocol", "PlanChecks"]

log = logging.getLogger(__name__)

ItemCheck = Callable[[mi.MissionItem], "tuple[int, str] | None"]
MissionCheck = Callable[[list[mi.MissionItem]], "str | None"]
_LEGACY_FRAME = {5: 0, 6: 3, 11: 10}
MISSION, FENCE, RALLY, ALL_TYPES = 0, 1, 2, 255  # MAV_MISSION_TYPE
_PLAN_NAME = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}


@dataclass(frozen=True, kw_only=True)
class PlanChecks:
    """The checks of one plan type: per item (result and reason, or ``None``), then the whole plan (reason)."""

    check_item: ItemCheck
    check_plan: MissionCheck


@dataclass(kw_only=True)
class _Upload:
    partner: Peer
    count: int
    mission_type: int = MISSION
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
    """Stores the mission (and fence and rally plans) and runs uploads/downloads for any number of partners."""

    def __init__(
        self,
        *,
        check_item: ItemCheck,
        check_mission: MissionCheck,
        plan_checks: Mapping[int, PlanChecks] | None = None,
        max_items: int = 1000,
        retry_s: float = 0.25,
        timeout_s: float = 5.0,
    ) -> None:
        if max_items < 1 or retry_s <= 0.0 or timeout_s <= retry_s:
            raise ValueError("max_items >= 1 and 0 < retry_s < timeout_s required")
        self._checks = {**(plan_checks or {}), MISSION: PlanChecks(check_item=check_item, check_plan=check_mission)}
        self.max_items = max_items
        self.retry_s = retry_s
        self.timeout_s = timeout_s
        self.plans: dict[int, tuple[mi.MissionItem, ...]] = dict.fromkeys(self._checks, ())
        self.versions: dict[int, int] = dict.fromkeys(self._checks, 0)  # +1 each time a plan is stored or cleared
        self.events: list[str] = []  # transfer events for the flight log, drained by the owner
        self._upload: _Upload | None = None
        self._done: tuple[Peer, int, int] | None = None  # last accepted upload: partner, count, type (re-ACK)

    @property
    def items(self) -> tuple[mi.MissionItem, ...]:
        """The stored mission (type MISSION)."""
        return self.plans[MISSION]

    @property
    def version(self) -> int:
        """Version of the stored mission (type MISSION)."""
        return self.versions[MISSION]

    # -- helpers ------------------------------------------------------------------------------------------------

    def _ack(self, peer: Peer, result: int, mission_type: int = MISSION) -> Outgoing:
        msg = mavlink.MAVLink_mission_ack_message(peer.system, peer.component, result, mission_type)
        return Outgoing(msg=msg, link_id=peer.link_id)

    def _request(self, upload: _Upload, now_s: float) -> Outgoing:
        upload.last_request_s = now_s
        seq, peer, kind = len(upload.items), upload.partner, upload.mission_type
        if upload.legacy:
            msg: Any = mavlink.MAVLink_mission_request_message(peer.system, peer.component, seq, kind)
        else:
            msg = mavlink.MAVLink_mission_request_int_message(peer.system, peer.component, seq, kind)
        return Outgoing(msg=msg, link_id=peer.link_id)

    def _store(self, items: list[mi.MissionItem], mission_type: int = MISSION) -> None:
        self.plans[mission_type] = tuple(items)
        self.versions[mission_type] += 1
        if self._done is not None and self._done[2] == mission_type:
            self._done = None

    def _refuse(self, peer: Peer, result: int, reason: str, mission_type: int = MISSION) -> list[Outgoing]:
        name = _PLAN_NAME[mission_type]
        self.events.append(f"{name} upload refused: {reason}")
        log.info("%s upload refused: %s", name, reason)
        text = f"{name.capitalize()} refused: {reason}"
        return [self._ack(peer, result, mission_type), Outgoing(msg=statustext(WARNING, text))]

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
            name = _PLAN_NAME[upload.mission_type]
            self.events.append(f"{name} upload timed out")
            return [
                self._ack(upload.partner, mi.MISSION_OPERATION_CANCELLED, upload.mission_type),
                Outgoing(msg=statustext(WARNING, f"{name.capitalize()} upload timed out")),
            ]
        if now_s - upload.last_request_s >= self.retry_s:
            return [self._request(upload, now_s)]
        return []

    # -- upload -------------------------------------------------------------------------------------------------

    def _on_count(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type, count = int(msg.mission_type), int(msg.count)
        if self._upload is not None and self._upload.partner != peer:
            return [self._ack(peer, mi.MISSION_ERROR, mission_type)]
        if mission_type not in self._checks:
            return [self._ack(peer, mi.MISSION_UNSUPPORTED, mission_type)]
        name = _PLAN_NAME[mission_type]
        if count > self.max_items:
            self._upload = None
            return self._refuse(peer, mi.MISSION_NO_SPACE, f"{count} items > {self.max_items}", mission_type)
        if count == 0:
            self._upload = None
            self._store([], mission_type)
            self.events.append(f"{name} cleared by empty upload")
            return [self._ack(peer, mi.MISSION_ACCEPTED, mission_type)]
        self._upload = _Upload(partner=peer, count=count, mission_type=mission_type, last_rx_s=now_s)
        self.events.append(f"{name} upload started: {count} items")
        return [self._request(self._upload, now_s)]

    def _on_item(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        upload, mission_type = self._upload, int(msg.mission_type)
        if upload is None or upload.partner != peer:
            done = self._done
            if upload is None and done == (peer, int(msg.seq) + 1, mission_type):
                return [self._ack(peer, mi.MISSION_ACCEPTED, mission_type)]  # the final ACK was lost: send it again
            return []
        if mission_type != upload.mission_type or int(msg.seq) != len(upload.items):
            return []
        upload.legacy = msg.get_type() == "MISSION_ITEM"
        item = _item_from(msg)
        checks = self._checks[mission_type]
        problem = checks.check_item(item)
        if problem is not None:
            self._upload = None
            return self._refuse(peer, problem[0], problem[1], mission_type)
        upload.items.append(item)
        if len(upload.items) < upload.count:
            return [self._request(upload, now_s)]
        self._upload = None
        reason = checks.check_plan(upload.items)
        if reason is not None:
            return self._refuse(peer, mi.MISSION_INVALID, reason, mission_type)
        self._store(upload.items, mission_type)
        self._done = (peer, upload.count, mission_type)
        self.events.append(f"{_PLAN_NAME[mission_type]} stored: {upload.count} items")
        return [self._ack(peer, mi.MISSION_ACCEPTED, mission_type)]

    def _on_ack(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        upload = self._upload
        if upload is not None and upload.partner == peer and int(msg.type) == mi.MISSION_OPERATION_CANCELLED:
            self._upload = None
            self.events.append(f"{_PLAN_NAME[upload.mission_type]} upload cancelled by the partner")
        return []

    # -- download and clear -------------------------------------------------------------------------------------

    def _on_request_list(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type = int(msg.mission_type)
        count = len(self.plans.get(mission_type, ()))
        reply = mavlink.MAVLink_mission_count_message(peer.system, peer.component, count, mission_type)
        return [Outgoing(msg=reply, link_id=peer.link_id)]

    def _on_request(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        seq, mission_type = int(msg.seq), int(msg.mission_type)
        stored = self.plans.get(mission_type, ())
        if not 0 <= seq < len(stored):
            return [self._ack(peer, mi.MISSION_INVALID_SEQUENCE, mission_type)]
        item = stored[seq]
        fields = (item.command, item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4)
        if msg.get_type() == "MISSION_REQUEST_INT":
            position = (item.x_dege7, item.y_dege7, item.z_m)
            reply: Any = mavlink.MAVLink_mission_item_int_message(
                peer.system, peer.component, seq, item.frame, *fields, *position, mission_type
            )
        else:
            frame = _LEGACY_FRAME.get(item.frame, item.frame)
            x, y = item.x_dege7 * 1e-7, item.y_dege7 * 1e-7
            reply = mavlink.MAVLink_mission_item_message(
                peer.system, peer.component, seq, frame, *fields, x, y, item.z_m, mission_type
            )
        return [Outgoing(msg=reply, link_id=peer.link_id)]

    def _on_clear(self, msg: Any, peer: Peer, now_s: float) -> list[Outgoing]:
        mission_type = int(msg.mission_type)
        for kind in self.plans if mission_type == ALL_TYPES else [mission_type]:
            if kind in self.plans:
                self._store([], kind)
                self.events.append(f"{_PLAN_NAME[kind]} cleared")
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
