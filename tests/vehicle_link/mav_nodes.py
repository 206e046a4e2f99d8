"""MAVLink nodes for router tests: each builds real frames (pymavlink's encoder) with its own ids and sequence."""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from vehicle_link.frames import parse_frame


class Node:
    """A MAVLink node ``system/component``; ``key`` signs every frame it builds."""

    def __init__(self, system: int, component: int, key: bytes | None = None) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self.decoder = mavlink.MAVLink(None)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 1
            self.mav.signing.timestamp = 1

    def frame(self, name: str, *args: Any) -> bytes:
        msg = getattr(self.mav, f"{name}_encode")(*args)
        raw = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256  # as MAVLink.send does
        return raw

    def message(self, name: str, *args: Any) -> Any:
        """The message as a receiver decodes it (header ids set, floats rounded to float32)."""
        return self.decode(self.frame(name, *args))

    def heartbeat(self, *, autopilot: bool = False) -> bytes:
        if autopilot:
            return self.frame("heartbeat", 2, 12, 0, 0, 3, 3)  # quadrotor, PX4
        return self.frame("heartbeat", 6, 8, 0, 0, 4, 3)  # GCS, no autopilot

    def ping(self, seq: int, target: tuple[int, int], time_usec: int = 0) -> bytes:
        return self.frame("ping", time_usec, seq, *target)

    def decode(self, raw: bytes) -> Any:
        messages = self.decoder.parse_buffer(raw) or []
        assert len(messages) == 1, raw
        return messages[0]


def target_of(raw: bytes) -> tuple[int, int]:
    frame = parse_frame(raw)
    assert frame is not None
    return frame.target
