"""The autopilot's side of the MAVLink mission protocol, played towards ground stations (sans-I/O).

A gateway that plans the missions a GCS uploads answers the GCS's mission protocol itself. This module is that
answer, written from the protocol description (https://mavlink.io/en/services/mission.html, "Upload",
"Download", "Timeouts and Retries", "Errors/Completion") and independent of ``sim/mission_protocol.py``, so that a
bug shared by the two cannot pass both sides' tests. Only the MISSION plan type is served.

Upload (GCS -> us):

* MISSION_COUNT opens a transfer unless one is running (``ERROR`` + "busy (upload from S/C)"), ``admit``
  refuses it (e.g. no vehicle link), or the count is above ``max_items`` (``NO_SPACE``);
* items are requested one by one with MISSION_REQUEST_INT (MISSION_REQUEST once the GCS answered with the float
  MISSION_ITEM), re-requested after ``request_retry_s`` of silence; the transfer is abandoned after
  ``inactivity_timeout_s`` without a message from the GCS; a COUNT from the same GCS restarts it; a MISSION_ACK
  from the GCS cancels it;
* each item is handed to ``check_item`` as it arrives, so a refusal names the right item: the MISSION_ACK carries
  the refusal's MAV_MISSION_RESULT and a STATUSTEXT its text;
* after the last item the final ACK is **held**: :meth:`take_requests` yields an :class:`UploadReceived`, and
  the owner answers later with :meth:`finish`. Meanwhile MISSION_REQUEST_INT for the last item is re-sent every
  ``keepalive_s`` (QGroundControl restarts its 1.5 s ACK timer on a repeated request), and after
  ``ack_hold_max_s`` the GCS gets ``ERROR`` and the owner an :class:`UploadEnded`;
* the last item arriving again after the final ACK re-sends that ACK (the ACK is the message most often lost).

Download (us -> GCS): MISSION_REQUEST_LIST -> MISSION_COUNT of :attr:`MissionServer.items`; every
MISSION_REQUEST_INT / MISSION_REQUEST is answered, in any order and any number of times (an out-of-range
request gets ``INVALID_SEQUENCE``); the GCS's closing MISSION_ACK needs no answer. MISSION_CLEAR_ALL yields a
:class:`ClearRequested`, answered by :meth:`finish` too.

Outgoing messages are pymavlink message objects addressed to the GCS; the owner sends STATUSTEXT as its own
component and everything else as the autopilot (``system_id``/1).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from vehicle_link.mavlink import dialect
from vehicle_link.mission_item import MissionItem, MissionType, item_from_message, item_to_message

__all__ = [
    "ClearRequested",
    "MissionServer",
    "Rejection",
    "ServerTimings",
    "UploadEnded",
    "UploadReceived",
    "statustext_messages",
]

_log = logging.getLogger(__name__)

ACCEPTED = 0
ERROR = 1
NO_SPACE = 4
INVALID_PARAM5_X = 10
INVALID_SEQUENCE = 13
OPERATION_CANCELLED = 15
SEVERITY_ERROR = 3
SEVERITY_INFO = 6
_GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
_TEXT_CHUNK = 50

Partner = tuple[int, int]


@dataclass(frozen=True, kw_only=True)
class ServerTimings:
    """The server's timers, seconds (the spec's item timeout is 250 ms; QGC's ACK timeout 1.5 s, which it restarts on
    every request: ``keepalive_s`` 0.5 leaves a second of margin for a loaded machine; at 1.0 s, 3 of 20 uploads
    through 30 % loss lost QGC's patience on this 2-core machine under load)."""

    request_retry_s: float = 0.25
    inactivity_timeout_s: float = 5.0
    keepalive_s: float = 0.5
    ack_hold_max_s: float = 30.0
    ack_repeat_window_s: float = 5.0

    def __post_init__(self) -> None:
        for name in ("request_retry_s", "inactivity_timeout_s", "keepalive_s", "ack_hold_max_s", "ack_repeat_window_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0 s, got {value}")
        if self.inactivity_timeout_s <= self.request_retry_s:
            raise ValueError(f"inactivity_timeout_s must be > request_retry_s, got {self.inactivity_timeout_s}")


@dataclass(frozen=True)
class Rejection:
    """Why something is refused: a MAV_MISSION_RESULT for the MISSION_ACK and the STATUSTEXT shown to the user."""

    result: int
    text: str


@dataclass(frozen=True)
class UploadReceived:
    """Every item of an upload arrived and passed ``check_item``; answer with :meth:`MissionServer.finish`."""

    partner: Partner
    items: tuple[MissionItem, ...]


@dataclass(frozen=True)
class ClearRequested:
    """The GCS sent MISSION_CLEAR_ALL; answer with :meth:`MissionServer.finish`."""

    partner: Partner


@dataclass(frozen=True)
class UploadEnded:
    """An upload ended without :meth:`MissionServer.finish`: ``reason`` is ``cancelled``, ``timeout`` or
    ``ack_hold`` (the final ACK was held for ``ack_hold_max_s``: the GCS got ERROR)."""

    partner: Partner
    reason: str


Request = UploadReceived | ClearRequested | UploadEnded
ItemCheck = Callable[[MissionItem, int], Rejection | None]
Admit = Callable[[Partner, int], Rejection | None]


@dataclass
class _Upload:
    partner: Partner
    count: int
    last_rx_s: float
    last_request_s: float
    items: list[MissionItem]
    legacy: bool = False
    held_since_s: float | None = None


def statustext_messages(text: str, severity: int, chunk_id: int) -> list[Any]:
    """STATUSTEXT messages carrying ``text`` (50 characters a chunk; ``chunk_id`` links chunks of a long text)."""
    data = text.encode("ascii", "replace")
    if len(data) <= _TEXT_CHUNK:
        return [dialect.MAVLink_statustext_message(severity, data, 0, 0)]
    chunks = [data[i : i + _TEXT_CHUNK] for i in range(0, len(data), _TEXT_CHUNK)]
    return [dialect.MAVLink_statustext_message(severity, c, chunk_id, n) for n, c in enumerate(chunks)]


class MissionServer:
    """Serve uploads and downloads of the MISSION plan to GCSs, as the autopilot ``system_id``/1."""

    def __init__(
        self,
        *,
        check_item: ItemCheck,
        admit: Admit | None = None,
        max_items: int = 100,
        timings: ServerTimings | None = None,
    ) -> None:
        if not 1 <= max_items <= 65535:
            raise ValueError(f"max_items must be in [1, 65535], got {max_items}")
        self._check_item = check_item
        self._admit = admit
        self.max_items = max_items
        self.timings = timings or ServerTimings()
        self.items: tuple[MissionItem, ...] = ()
        self._upload: _Upload | None = None
        self._clears: set[Partner] = set()
        self._recent_acks: dict[Partner, tuple[int, int, float]] = {}
        self._requests: list[Request] = []
        self._chunk_id = 0

    @property
    def busy(self) -> bool:
        """True while an upload is being received or its final ACK is held."""
        return self._upload is not None

    @property
    def holding(self) -> Partner | None:
        """The GCS whose final ACK is held, if any."""
        upload = self._upload
        return upload.partner if upload is not None and upload.held_since_s is not None else None

    def set_mission(self, items: Sequence[MissionItem]) -> None:
        """The mission served to downloads (seq 0..n-1)."""
        self.items = tuple(items)

    def take_requests(self) -> list[Request]:
        """What the owner must act on since the last call."""
        requests, self._requests = self._requests, []
        return requests

    def statustext(self, text: str, severity: int = SEVERITY_INFO) -> list[Any]:
        self._chunk_id = self._chunk_id % 65535 + 1
        return statustext_messages(text, severity, self._chunk_id)

    # -- input -------------------------------------------------------------------------------------------------

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Feed one message a GCS addressed to the autopilot; returns the replies."""
        if int(getattr(msg, "mission_type", 0)) != MissionType.MISSION:
            return []
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            return self._on_count(partner, int(msg.count), now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(partner, msg, now_s)
        if kind == "MISSION_ACK":
            return self._on_gcs_ack(partner, now_s)
        if kind == "MISSION_REQUEST_LIST":
            return [dialect.MAVLink_mission_count_message(*partner, len(self.items), MissionType.MISSION)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_download_request(partner, int(msg.seq), legacy=kind == "MISSION_REQUEST")
        if kind == "MISSION_CLEAR_ALL":
            return self._on_clear(partner, now_s)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Advance the clock: re-request an item, keep a held GCS waiting, or give up."""
        upload = self._upload
        if upload is None:
            return []
        t = self.timings
        if upload.held_since_s is not None:
            if now_s - upload.held_since_s >= t.ack_hold_max_s:
                self._requests.append(UploadEnded(upload.partner, "ack_hold"))
                return self._end(upload, ERROR, now_s) + self.statustext(
                    f"msf: no result within {t.ack_hold_max_s:g} s", SEVERITY_ERROR
                )
            if upload.count > 0 and now_s - upload.last_request_s >= t.keepalive_s:
                return [self._request(upload, upload.count - 1, now_s)]
            return []  # (an empty upload has no last item to ask for again)
        if now_s - upload.last_rx_s >= t.inactivity_timeout_s:
            _log.info("upload from %d/%d abandoned: silent for %.1f s", *upload.partner, t.inactivity_timeout_s)
            self._upload = None
            self._requests.append(UploadEnded(upload.partner, "timeout"))
            return []
        if now_s - upload.last_request_s >= t.request_retry_s:
            return [self._request(upload, len(upload.items), now_s)]
        return []

    # -- answers from the owner --------------------------------------------------------------------------------

    def finish(
        self, partner: Partner, result: int, now_s: float, text: str | None = None, severity: int = SEVERITY_INFO
    ) -> list[Any]:
        """The final MISSION_ACK (``result``) for ``partner``'s held upload or clear, and ``text`` as STATUSTEXT.

        Nothing is sent for a partner with nothing held (it timed out or cancelled meanwhile)."""
        out: list[Any] = []
        upload = self._upload
        if upload is not None and upload.partner == partner and upload.held_since_s is not None:
            out = self._end(upload, result, now_s)
        elif partner in self._clears:
            self._clears.discard(partner)
            out = [self._ack(partner, result)]
        else:
            return []
        if text:
            out += self.statustext(text, severity)
        return out

    # -- upload ------------------------------------------------------------------------------------------------

    def _on_count(self, partner: Partner, count: int, now_s: float) -> list[Any]:
        upload = self._upload
        if upload is not None and (upload.partner != partner or upload.held_since_s is not None):
            busy_with = f"{upload.partner[0]}/{upload.partner[1]}"
            return self._refuse(partner, Rejection(ERROR, f"msf: busy (upload from {busy_with})"))
        if count > self.max_items:
            return self._refuse(partner, Rejection(NO_SPACE, f"msf: at most {self.max_items} waypoints"))
        refusal = self._admit(partner, count) if self._admit is not None else None
        if refusal is not None:
            return self._refuse(partner, refusal)
        self._recent_acks.pop(partner, None)
        upload = _Upload(partner=partner, count=count, last_rx_s=now_s, last_request_s=now_s, items=[])
        self._upload = upload
        if count == 0:
            return self._hold(upload, now_s)
        return [self._request(upload, 0, now_s)]

    def _on_item(self, partner: Partner, msg: Any, now_s: float) -> list[Any]:
        upload = self._upload
        seq = int(msg.seq)
        if upload is None or upload.partner != partner:
            return self._repeat_ack(partner, seq, now_s)
        upload.last_rx_s = now_s
        if upload.held_since_s is not None or seq != len(upload.items):
            return []  # a repeat, or out of order: the next request asks again
        upload.legacy = msg.get_type() == "MISSION_ITEM"
        item = _item_of(msg)
        refusal = item if isinstance(item, Rejection) else self._check_item(item, upload.count)
        if refusal is not None:
            self._upload = None
            return [self._ack(partner, refusal.result), *self.statustext(refusal.text, SEVERITY_ERROR)]
        upload.items.append(item)  # type: ignore[arg-type]
        if len(upload.items) == upload.count:
            return self._hold(upload, now_s)
        return [self._request(upload, len(upload.items), now_s)]

    def _hold(self, upload: _Upload, now_s: float) -> list[Any]:
        upload.held_since_s = now_s
        upload.last_request_s = now_s
        self._requests.append(UploadReceived(upload.partner, tuple(upload.items)))
        return []

    def _on_gcs_ack(self, partner: Partner, now_s: float) -> list[Any]:
        upload = self._upload
        if upload is not None and upload.partner == partner:
            _log.info("upload from %d/%d cancelled by the GCS", *partner)
            self._upload = None
            self._requests.append(UploadEnded(partner, "cancelled"))
        return []  # otherwise the end of a download: nothing to answer

    def _repeat_ack(self, partner: Partner, seq: int, now_s: float) -> list[Any]:
        recent = self._recent_acks.get(partner)
        if recent is None:
            return []
        result, last_seq, at_s = recent
        if seq != last_seq or now_s - at_s > self.timings.ack_repeat_window_s:
            return []
        return [self._ack(partner, result)]

    def _end(self, upload: _Upload, result: int, now_s: float) -> list[Any]:
        self._upload = None
        if upload.count > 0:
            self._recent_acks[upload.partner] = (result, upload.count - 1, now_s)
        return [self._ack(upload.partner, result)]

    def _refuse(self, partner: Partner, refusal: Rejection) -> list[Any]:
        return [self._ack(partner, refusal.result), *self.statustext(refusal.text, SEVERITY_ERROR)]

    def _request(self, upload: _Upload, seq: int, now_s: float) -> Any:
        upload.last_request_s = now_s
        if upload.legacy:
            return dialect.MAVLink_mission_request_message(*upload.partner, seq, MissionType.MISSION)
        return dialect.MAVLink_mission_request_int_message(*upload.partner, seq, MissionType.MISSION)

    def _ack(self, partner: Partner, result: int) -> Any:
        return dialect.MAVLink_mission_ack_message(*partner, result, MissionType.MISSION)

    # -- download and clear ------------------------------------------------------------------------------------

    def _on_download_request(self, partner: Partner, seq: int, *, legacy: bool) -> list[Any]:
        if not 0 <= seq < len(self.items):
            return [self._ack(partner, INVALID_SEQUENCE)]
        item = self.items[seq]
        if legacy:
            return [_legacy_item_message(item, partner)]
        return [item_to_message(item, *partner)]

    def _on_clear(self, partner: Partner, now_s: float) -> list[Any]:
        upload = self._upload
        if upload is not None and upload.partner != partner:
            busy_with = f"{upload.partner[0]}/{upload.partner[1]}"
            return self._refuse(partner, Rejection(ERROR, f"msf: busy (upload from {busy_with})"))
        if partner not in self._clears:
            self._clears.add(partner)
            self._requests.append(ClearRequested(partner))
        return []


def _item_of(msg: Any) -> MissionItem | Rejection:
    """The item a MISSION_ITEM_INT or MISSION_ITEM carries, or why it cannot be one."""
    seq = int(msg.seq)
    if msg.get_type() == "MISSION_ITEM_INT":
        try:
            return item_from_message(msg)
        except ValueError as error:
            return Rejection(ERROR, f"msf: item {seq}: {error}")
    scale = 1e7 if int(msg.frame) in _GLOBAL_FRAMES else 1e4
    x, y = float(msg.x), float(msg.y)
    if not (math.isfinite(x) and abs(x * scale) < 2**31):
        return Rejection(INVALID_PARAM5_X, f"msf: item {seq}: x {x} not a coordinate")
    if not (math.isfinite(y) and abs(y * scale) < 2**31):
        return Rejection(INVALID_PARAM5_X + 1, f"msf: item {seq}: y {y} not a coordinate")
    try:
        return MissionItem(
            seq=seq,
            frame=int(msg.frame),
            command=int(msg.command),
            current=1 if msg.current else 0,
            autocontinue=1 if msg.autocontinue else 0,
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x_dege7=round(x * scale),
            y_dege7=round(y * scale),
            z_m=float(msg.z) if math.isfinite(msg.z) else 0.0,
        )
    except ValueError as error:
        return Rejection(ERROR, f"msf: item {seq}: {error}")


def _legacy_item_message(item: MissionItem, partner: Partner) -> Any:
    scale = 1e7 if item.frame in _GLOBAL_FRAMES else 1e4
    return dialect.MAVLink_mission_item_message(
        *partner,
        item.seq,
        item.frame,
        item.command,
        item.current,
        item.autocontinue,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        item.x_dege7 / scale,
        item.y_dege7 / scale,
        item.z_m,
        item.mission_type,
    )
