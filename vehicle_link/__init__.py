"""The ground side of MAVLink: mission transfer, commands, telemetry and offboard streaming (pymavlink only).

Public API (checked by a test): the :class:`VehicleLink` facade and its transports, the sans-I/O protocol state
machines, plan-file reading, plan <-> mission conversion, exports and the exception hierarchy.
"""

from vehicle_link.command import Command, CommandOutcome, CommandTimings
from vehicle_link.errors import (
    CommandError,
    CommandTimeout,
    LinkError,
    LinkLost,
    MissionCancelled,
    MissionError,
    MissionProtocolError,
    MissionRejected,
    MissionTimeout,
    OffboardError,
    PlanFileError,
    VehicleNotFound,
)
from vehicle_link.export import to_qgc_plan, to_qgc_plan_text, to_wpl_text
from vehicle_link.heartbeat import Heartbeat, HeartbeatTimings, VehicleHeartbeat
from vehicle_link.link import LinkConfig, VehicleLink
from vehicle_link.mission_clear import MissionClear
from vehicle_link.mission_download import MissionDownload
from vehicle_link.mission_item import MissionItem, MissionType
from vehicle_link.mission_upload import MissionUpload
from vehicle_link.offboard import OffboardStreamer, PositionTargetNed, VelocityTargetNed, enu_to_ned
from vehicle_link.plan_file import Home, Plan, VehicleLimits, load_plan, plan_from_dict
from vehicle_link.plan_mission import MissionOptions, enu_to_geodetic, geodetic_to_enu, mission_to_enu, plan_to_mission
from vehicle_link.telemetry import Telemetry, TelemetrySnapshot
from vehicle_link.traffic import Track, Traffic
from vehicle_link.transfer import Peer, TransferOutcome, TransferStats, TransferTimings
from vehicle_link.transport import MavutilTransport, MemoryTransport, Transport, TransportClosed, memory_pair

__all__ = [
    "Command",
    "CommandError",
    "CommandOutcome",
    "CommandTimeout",
    "CommandTimings",
    "Heartbeat",
    "HeartbeatTimings",
    "Home",
    "LinkConfig",
    "LinkError",
    "LinkLost",
    "MavutilTransport",
    "MemoryTransport",
    "MissionCancelled",
    "MissionClear",
    "MissionDownload",
    "MissionError",
    "MissionItem",
    "MissionOptions",
    "MissionProtocolError",
    "MissionRejected",
    "MissionTimeout",
    "MissionType",
    "MissionUpload",
    "OffboardError",
    "OffboardStreamer",
    "Peer",
    "Plan",
    "PlanFileError",
    "PositionTargetNed",
    "Telemetry",
    "TelemetrySnapshot",
    "Track",
    "Traffic",
    "TransferOutcome",
    "TransferStats",
    "TransferTimings",
    "Transport",
    "TransportClosed",
    "VehicleHeartbeat",
    "VehicleLimits",
    "VehicleLink",
    "VehicleNotFound",
    "VelocityTargetNed",
    "enu_to_geodetic",
    "enu_to_ned",
    "geodetic_to_enu",
    "load_plan",
    "memory_pair",
    "mission_to_enu",
    "plan_from_dict",
    "plan_to_mission",
    "to_qgc_plan",
    "to_qgc_plan_text",
    "to_wpl_text",
]
