"""Offboard flights with an avoider: the sans-I/O ground loop, its async runner, and the lockstep harness.

``FlightController`` (``controller``) is the ground loop as a sans-I/O machine; ``FlightLoop`` (``loop``) runs it
over a ``vehicle_link`` transport with asyncio (``msf-gcs fly`` and the REST route use it); ``fly_lockstep``
(``lockstep``) runs it against the simulator's sans-I/O autopilot on one simulated clock; ``avoiders`` holds the
avoider registry; ``plan`` reads a plan file into a ``FlightPlan``; ``summary`` the flight summary.
"""

from msf_gcs.flight.avoiders import AVOIDERS, ApfAvoider, Avoider, available_avoiders, make_avoider
from msf_gcs.flight.controller import FlightConfig, FlightController, FlightEvent, FlightOutcome, Phase
from msf_gcs.flight.lockstep import LockstepResult, fly_lockstep
from msf_gcs.flight.loop import FlightLoop
from msf_gcs.flight.plan import FlightPlan
from msf_gcs.flight.summary import flight_summary, setpoint_stats

__all__ = [
    "AVOIDERS",
    "ApfAvoider",
    "Avoider",
    "FlightConfig",
    "FlightController",
    "FlightEvent",
    "FlightLoop",
    "FlightOutcome",
    "FlightPlan",
    "LockstepResult",
    "Phase",
    "available_avoiders",
    "flight_summary",
    "fly_lockstep",
    "make_avoider",
    "setpoint_stats",
]
