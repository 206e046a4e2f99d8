"""A mission item in MAVLink terms (MISSION_ITEM_INT), independent of any MAVLink library object."""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass
from typing import Any

from vehicle_link.mavlink import dialect

__all__ = ["MissionItem", "MissionType", "item_from_message", "item_to_message"]


class MissionType(enum.IntEnum):
    """MAV_MISSION_TYPE: which of the vehicle's three plans a transfer addresses."""

    MISSION = 0
    FENCE = 1
    RALLY = 2


@dataclass(frozen=True, kw_only=True)
class MissionItem:
    """One MISSION_ITEM_INT. ``x_dege7``/``y_dege7`` are latitude/longitude in 1e-7 degrees for global frames
    (local frames use metres x 1e4, as MAVLink specifies); ``z_m`` is the altitude in metres in ``frame``."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x_dege7: int = 0
    y_dege7: int = 0
    z_m: float = 0.0
    mission_type: int = MissionType.MISSION

    def __post_init__(self) -> None:
        if not 0 <= self.seq <= 0xFFFF:
            raise ValueError(f"seq must be in [0, 65535], got {self.seq}")
        if not 0 <= self.frame <= 0xFF:
            raise ValueError(f"frame must be in [0, 255], got {self.frame}")
        if not 0 <= self.command <= 0xFFFF:
            raise ValueError(f"command must be in [0, 65535], got {self.command}")
        if self.current not in (0, 1) or self.autocontinue not in (0, 1):
            raise ValueError(f"current and autocontinue must be 0 or 1, got {self.current}, {self.autocontinue}")
        for name in ("x_dege7", "y_dege7"):
            value = getattr(self, name)
            if not -(2**31) <= value < 2**31:
                raise ValueError(f"{name} must fit int32, got {value}")
        if not math.isfinite(self.z_m):
            raise ValueError(f"z_m must be finite, got {self.z_m}")
        if self.mission_type not in tuple(MissionType):
            raise ValueError(f"mission_type must be 0, 1 or 2, got {self.mission_type}")

    def same_content(self, other: MissionItem) -> bool:
        """True when both items mean the same thing (``current`` is the vehicle's state, so it is ignored).

        Floats are compared as float32, the precision they travel in."""
        return (
            self.seq == other.seq
            and self.frame == other.frame
            and self.command == other.command
            and self.autocontinue == other.autocontinue
            and self.x_dege7 == other.x_dege7
            and self.y_dege7 == other.y_dege7
            and self.mission_type == other.mission_type
            and all(
                _same_float32(a, b)
                for a, b in zip(
                    (self.param1, self.param2, self.param3, self.param4, self.z_m),
                    (other.param1, other.param2, other.param3, other.param4, other.z_m),
                    strict=True,
                )
            )
        )


def _same_float32(a: float, b: float) -> bool:
    return bool(struct.pack("<f", a) == struct.pack("<f", b))


def item_to_message(item: MissionItem, target_system: int, target_component: int) -> Any:
    """The MISSION_ITEM_INT message carrying ``item`` to ``target_system``/``target_component``."""
    return dialect.MAVLink_mission_item_int_message(
        target_system,
        target_component,
        item.seq,
        item.frame,
        item.command,
        item.current,
        item.autocontinue,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        item.x_dege7,
        item.y_dege7,
        item.z_m,
        item.mission_type,
    )


def item_from_message(msg: Any) -> MissionItem:
    """The item a received MISSION_ITEM_INT carries (floats as received, NaN kept)."""
    return MissionItem(
        seq=msg.seq,
        frame=msg.frame,
        command=msg.command,
        current=1 if msg.current else 0,
        autocontinue=1 if msg.autocontinue else 0,
        param1=float(msg.param1),
        param2=float(msg.param2),
        param3=float(msg.param3),
        param4=float(msg.param4),
        x_dege7=int(msg.x),
        y_dege7=int(msg.y),
        z_m=float(msg.z) if math.isfinite(msg.z) else 0.0,
        mission_type=int(getattr(msg, "mission_type", 0)),
    )
