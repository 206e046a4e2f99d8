"""The ground side of MAVLink: mission transfer, commands, telemetry and offboard streaming (pymavlink only).

Layout (``../shared/STYLE.md`` rule 6): each protocol is a sans-I/O state machine in its own module with
``start(now_s)``, ``on_message(msg, now_s)``, ``on_tick(now_s)`` and ``outcome``:

* ``mission_upload`` / ``mission_download`` / ``mission_clear``: the mission protocol (mission, fence, rally),
  robust on lossy links (inactivity deadline, not retry counts; see each module's docstring);
* ``command`` (COMMAND_LONG/INT), ``heartbeat``, ``offboard`` (setpoint streamer), ``telemetry``, ``traffic`` (ADS-B
  tracks and the radius registry) and ``clock`` (the control clock that follows the vehicle's ``time_boot_ms``).

``transport`` has the transport interface, a pymavlink ``mavutil`` implementation and an in-memory pair;
``link.VehicleLink`` is the one async facade that owns a transport and its tasks. ``plan_file`` reads
``msf-plan/1`` files, ``plan_mission`` turns a plan into mission items and back (the contract of issue 4),
``export`` writes QGroundControl ``.plan`` and ``QGC WPL 110`` files, ``errors`` the exception hierarchy.
``frames`` splits and checks raw MAVLink frames; ``router`` is a sans-I/O MAVLink router (mavlink-router's
rules) and ``mission_server`` the GCS-facing side of the mission protocol, for a gateway between ground stations
and vehicles.
Public API (checked by a test): the names in ``__all__``.
"""

from vehicle_link.clock import ControlClock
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
from vehicle_link.frames import Frame, FrameSplitter, parse_frame
from vehicle_link.heartbeat import Heartbeat, HeartbeatTimings, VehicleHeartbeat
from vehicle_link.link import LinkConfig, VehicleLink
from vehicle_link.mission_clear import MissionClear
from vehicle_link.mission_download import MissionDownload
from vehicle_link.mission_item import MissionItem, MissionType
from vehicle_link.mission_server import (
    ClearRequested,
    MissionServer,
    Rejection,
    ServerTimings,
    UploadEnded,
    UploadReceived,
)
from vehicle_link.mission_upload import MissionUpload
from vehicle_link.offboard import (
    OffboardStreamer,
    PositionTargetNed,
    PositionVelocityTargetNed,
    VelocityTargetNed,
    enu_to_ned,
)
from vehicle_link.plan_file import Home, Plan, VehicleLimits, load_plan, plan_from_dict
from vehicle_link.plan_mission import MissionOptions, enu_to_geodetic, geodetic_to_enu, mission_to_enu, plan_to_mission
from vehicle_link.router import ChannelCounters, ChannelOptions, Divert, Role, Router, RouterConfig, RouterEvent
from vehicle_link.telemetry import Telemetry, TelemetrySnapshot
from vehicle_link.traffic import RadiusRegistry, Track, Traffic
from vehicle_link.transfer import Peer, TransferOutcome, TransferStats, TransferTimings
from vehicle_link.transport import MavutilTransport, MemoryTransport, Transport, TransportClosed, memory_pair

__all__ = [
    "ChannelCounters",
    "ChannelOptions",
    "ClearRequested",
    "Command",
    "CommandError",
    "CommandOutcome",
    "CommandTimeout",
    "CommandTimings",
    "ControlClock",
    "Divert",
    "Frame",
    "FrameSplitter",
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
    "MissionServer",
    "MissionTimeout",
    "MissionType",
    "MissionUpload",
    "OffboardError",
    "OffboardStreamer",
    "Peer",
    "Plan",
    "PlanFileError",
    "PositionTargetNed",
    "PositionVelocityTargetNed",
    "RadiusRegistry",
    "Rejection",
    "Role",
    "Router",
    "RouterConfig",
    "RouterEvent",
    "ServerTimings",
    "Telemetry",
    "TelemetrySnapshot",
    "Track",
    "Traffic",
    "TransferOutcome",
    "TransferStats",
    "TransferTimings",
    "Transport",
    "TransportClosed",
    "UploadEnded",
    "UploadReceived",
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
    "parse_frame",
    "plan_from_dict",
    "plan_to_mission",
    "to_qgc_plan",
    "to_qgc_plan_text",
    "to_wpl_text",
]
