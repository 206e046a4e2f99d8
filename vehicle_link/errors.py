"""The typed exception hierarchy of the ground link.

Every failure a caller can act on has its own class with public attributes::

    LinkError
    ├── VehicleNotFound          no HEARTBEAT from an autopilot within ``timeout_s``
    ├── LinkLost                 the vehicle's HEARTBEAT stopped for ``silence_s``
    ├── CommandError             COMMAND_ACK with a result other than ACCEPTED (``command``, ``result``)
    │   └── CommandTimeout       no final COMMAND_ACK after all retries (``command``, ``attempts``)
    ├── OffboardError            the setpoint streamer refused to start or stalled
    └── MissionError             a mission transfer failed (``mission_type``)
        ├── MissionRejected      the vehicle answered MISSION_ACK with an error (``result``, ``result_name``)
        ├── MissionTimeout       nothing useful arrived for ``inactivity_s`` (``stage``)
        ├── MissionProtocolError the vehicle broke the protocol, e.g. an ACK before the last item (``detail``)
        └── MissionCancelled     the transfer was cancelled by us or by the vehicle

Names follow the spec (``MissionRejected``) rather than ruff's ``...Error`` suffix rule (N818).

Plan files that fail validation raise :class:`PlanFileError`, a ``ValueError`` naming the field.
"""

from __future__ import annotations

__all__ = [
    "CommandError",
    "CommandTimeout",
    "LinkError",
    "LinkLost",
    "MissionCancelled",
    "MissionError",
    "MissionProtocolError",
    "MissionRejected",
    "MissionTimeout",
    "OffboardError",
    "PlanFileError",
    "VehicleNotFound",
    "mission_result_name",
]

_MISSION_RESULT_NAMES = {
    0: "ACCEPTED",
    1: "ERROR",
    2: "UNSUPPORTED_FRAME",
    3: "UNSUPPORTED",
    4: "NO_SPACE",
    5: "INVALID",
    6: "INVALID_PARAM1",
    7: "INVALID_PARAM2",
    8: "INVALID_PARAM3",
    9: "INVALID_PARAM4",
    10: "INVALID_PARAM5_X",
    11: "INVALID_PARAM6_Y",
    12: "INVALID_PARAM7",
    13: "INVALID_SEQUENCE",
    14: "DENIED",
    15: "OPERATION_CANCELLED",
}


def mission_result_name(result: int) -> str:
    """The MAV_MISSION_RESULT name without its prefix, e.g. ``NO_SPACE`` for 4."""
    return _MISSION_RESULT_NAMES.get(result, f"UNKNOWN({result})")


class LinkError(Exception):
    """Base class of every ground-link failure."""


class VehicleNotFound(LinkError):  # noqa: N818
    """No autopilot HEARTBEAT arrived within ``timeout_s``."""

    def __init__(self, timeout_s: float) -> None:
        super().__init__(f"no vehicle answered within {timeout_s:g} s")
        self.timeout_s = timeout_s


class LinkLost(LinkError):  # noqa: N818
    """The vehicle's HEARTBEAT has been missing for ``silence_s``."""

    def __init__(self, silence_s: float) -> None:
        super().__init__(f"link lost: no heartbeat from the vehicle for {silence_s:.1f} s")
        self.silence_s = silence_s


class CommandError(LinkError):
    """The vehicle answered ``command`` with COMMAND_ACK ``result`` (MAV_RESULT) other than ACCEPTED."""

    def __init__(self, command: int, result: int, message: str | None = None) -> None:
        super().__init__(message or f"command {command} failed with MAV_RESULT {result}")
        self.command = command
        self.result = result


class CommandTimeout(CommandError):  # noqa: N818
    """No final COMMAND_ACK for ``command`` after ``attempts`` transmissions."""

    def __init__(self, command: int, attempts: int) -> None:
        super().__init__(command, -1, f"command {command}: no answer after {attempts} attempts")
        self.attempts = attempts


class OffboardError(LinkError):
    """The offboard setpoint streamer refused to start or noticed it stalled."""


class MissionError(LinkError):
    """A mission transfer (upload, download or clear) of ``mission_type`` (MAV_MISSION_TYPE) failed."""

    def __init__(self, message: str, mission_type: int = 0) -> None:
        super().__init__(message)
        self.mission_type = mission_type


class MissionRejected(MissionError):  # noqa: N818
    """The vehicle answered with MISSION_ACK ``result`` (MAV_MISSION_RESULT) other than ACCEPTED."""

    def __init__(self, result: int, mission_type: int = 0) -> None:
        self.result = result
        self.result_name = mission_result_name(result)
        super().__init__(f"vehicle rejected the mission transfer: {self.result_name} ({result})", mission_type)


class MissionTimeout(MissionError):  # noqa: N818
    """Nothing that advanced the transfer arrived for ``inactivity_s`` while in ``stage``."""

    def __init__(self, stage: str, inactivity_s: float, mission_type: int = 0) -> None:
        self.stage = stage
        self.inactivity_s = inactivity_s
        super().__init__(f"mission transfer timed out: no answer for {inactivity_s:g} s while {stage}", mission_type)


class MissionProtocolError(MissionError):
    """The vehicle broke the mission protocol (``detail`` says how)."""

    def __init__(self, detail: str, mission_type: int = 0) -> None:
        self.detail = detail
        super().__init__(f"mission protocol error: {detail}", mission_type)


class MissionCancelled(MissionError):  # noqa: N818
    """The transfer was cancelled (``by_vehicle`` is true when the vehicle sent OPERATION_CANCELLED)."""

    def __init__(self, by_vehicle: bool, mission_type: int = 0) -> None:
        self.by_vehicle = by_vehicle
        super().__init__("mission transfer cancelled" + (" by the vehicle" if by_vehicle else ""), mission_type)


class PlanFileError(ValueError):
    """A plan file is not a valid ``msf-plan/1`` object; the message names the field."""
