"""PX4 flight modes and their MAVLink encoding (``custom_mode = main << 16 | sub << 24``).

Source: PX4 ``src/modules/commander/px4_custom_mode.h`` (main modes MANUAL 1, POSCTL 3, AUTO 4, OFFBOARD 6; AUTO sub
modes READY 1, TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6; POSCTL sub mode ORBIT 1, PX4's
NAVIGATION_STATE_ORBIT).
"""

from __future__ import annotations

import enum

__all__ = ["LandedState", "Mode", "mode_from_custom"]


class Mode(enum.Enum):
    """The flight modes the simulator flies, valued by their PX4 (main, sub) mode pair."""

    MANUAL = (1, 0)
    POSCTL = (3, 0)
    ORBIT = (3, 1)
    READY = (4, 1)
    TAKEOFF = (4, 2)
    HOLD = (4, 3)
    MISSION = (4, 4)
    RTL = (4, 5)
    LAND = (4, 6)
    OFFBOARD = (6, 0)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return main << 16 | sub << 24


def mode_from_custom(main: int, sub: int) -> Mode | None:
    """The mode for a (main, sub) pair; AUTO with sub 0 means Hold as in PX4, another main mode with an unknown
    sub mode is that main mode; unknown pairs give ``None``."""
    if main == 4 and sub == 0:
        return Mode.HOLD
    for mode in Mode:
        if mode.value == (main, sub):
            return mode
    for mode in Mode:
        if main != 4 and mode.value == (main, 0):
            return mode
    return None


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4
