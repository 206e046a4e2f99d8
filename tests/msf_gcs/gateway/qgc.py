"""A ground station that plays QGroundControl's mission-upload timers with pymavlink (blocking; run it in a thread).

QGroundControl's ``PlanManager`` (``src/MissionManager/PlanManager.cc``): MISSION_COUNT to the autopilot
(component 1), each requested item sent at once; an ACK timeout of 1500 ms that restarts whenever a request
arrives (a repeated request re-sends its item); no request and no ACK for 1500 ms after the last item means "Vehicle
did not request all items" and the upload fails; the COUNT is retried up to 5 times while no request comes.
Download: MISSION_REQUEST_LIST, then MISSION_REQUEST_INT one by one (250 ms item timeout, 5 retries), ACK at the end.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from pymavlink import mavutil

from vehicle_link.mavlink import dialect
from vehicle_link.mission_item import MissionItem, item_from_message, item_to_message

ACK_TIMEOUT_S = 1.5
ITEM_TIMEOUT_S = 0.25
RETRIES = 5


@dataclass
class UploadResult:
    ack_type: int | None
    seconds: float
    statustext: list[str] = field(default_factory=list)
    requests: int = 0
    failure: str = ""
    ack_seconds: float | None = None  # MISSION_COUNT sent -> final MISSION_ACK received


class QgcClient:
    """A pymavlink connection (e.g. ``tcp:127.0.0.1:PORT``) with QGroundControl's ids 255/190."""

    def __init__(self, url: str, system: int = 255, component: int = 190) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=system, source_component=component)
        self.conn.mav = dialect.MAVLink(self.conn, srcSystem=system, srcComponent=component)
        self.target = 1
        self.own = system
        self.texts: list[str] = []
        self.seen: list[Any] = []

    def _recv(self, timeout_s: float) -> Any:
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        if msg is not None and msg.get_type() == "STATUSTEXT":
            self.texts.append(str(msg.text))
        if msg is not None:
            self.seen.append(msg)
        return msg

    def wait_heartbeat(self, timeout_s: float = 20.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self._recv(0.2)
            if msg is not None and msg.get_type() == "HEARTBEAT" and msg.autopilot != 8:
                self.target = msg.get_srcSystem()
                return
            self.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        raise TimeoutError("no autopilot heartbeat")

    def upload(self, items: list[MissionItem], mission_type: int = 0) -> UploadResult:
        start = time.monotonic()
        self.texts = []
        result = UploadResult(ack_type=None, seconds=0.0)
        count = dialect.MAVLink_mission_count_message(self.target, 1, len(items), mission_type)
        self.conn.mav.send(count)
        deadline = time.monotonic() + ACK_TIMEOUT_S
        retries = 0
        sent_last = False
        while True:
            msg = self._recv(max(deadline - time.monotonic(), 0.001))
            now = time.monotonic()
            if msg is None or now >= deadline:
                if now < deadline:
                    continue
                if not sent_last and result.requests == 0 and retries < RETRIES:
                    retries += 1
                    self.conn.mav.send(count)
                    deadline = now + ACK_TIMEOUT_S
                    continue
                result.failure = "Vehicle did not request all items" if sent_last else "no request"
                break
            kind = msg.get_type()
            if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.mission_type == mission_type:
                if msg.target_system != self.own:
                    continue
                result.requests += 1
                seq = int(msg.seq)
                if 0 <= seq < len(items):
                    self.conn.mav.send(item_to_message(items[seq], self.target, 1))
                    sent_last = sent_last or seq == len(items) - 1
                deadline = now + ACK_TIMEOUT_S  # QGC restarts its timer on every request, repeated ones too
            elif kind == "MISSION_ACK" and msg.mission_type == mission_type and msg.target_system == self.own:
                result.ack_type = int(msg.type)
                result.ack_seconds = time.monotonic() - start
                break
        end = time.monotonic() + 0.3  # the STATUSTEXT follows the ACK
        while time.monotonic() < end:
            self._recv(0.05)
        result.seconds = time.monotonic() - start
        result.statustext = list(self.texts)
        return result

    def download(self, mission_type: int = 0, timeout_s: float = 10.0) -> list[MissionItem]:
        deadline = time.monotonic() + timeout_s
        self.conn.mav.send(dialect.MAVLink_mission_request_list_message(self.target, 1, mission_type))
        count: int | None = None
        items: list[MissionItem] = []
        last_sent = time.monotonic()
        while time.monotonic() < deadline:
            msg = self._recv(ITEM_TIMEOUT_S)
            kind = msg.get_type() if msg is not None else ""
            if kind == "MISSION_COUNT" and count is None and msg.target_system == self.own:
                count = int(msg.count)
            elif kind == "MISSION_ITEM_INT" and count is not None and int(msg.seq) == len(items):
                items.append(item_from_message(msg))
            if count is not None and len(items) == count:
                self.conn.mav.send(dialect.MAVLink_mission_ack_message(self.target, 1, 0, mission_type))
                return items
            stalled = msg is None or time.monotonic() - last_sent > ITEM_TIMEOUT_S
            if stalled or kind in ("MISSION_COUNT", "MISSION_ITEM_INT"):
                last_sent = time.monotonic()
                if count is None:
                    request: Any = dialect.MAVLink_mission_request_list_message(self.target, 1, mission_type)
                else:
                    request = dialect.MAVLink_mission_request_int_message(self.target, 1, len(items), mission_type)
                self.conn.mav.send(request)
        raise TimeoutError(f"download: {len(items)} of {count} items")

    def close(self) -> None:
        self.conn.close()
