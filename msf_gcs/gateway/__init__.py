"""The MAVLink gateway of ``msf-gcs serve``: GCSs connect here instead of to the vehicle.

A router with mavlink-router's rules (``vehicle_link.router``) joins the vehicle, every GCS endpoint
(``endpoints``), the service's own ``VehicleLink`` and the mission broker (``broker``), which plans the sparse
missions GCSs upload (``legs``, ``checks``, ``planning``) and sends them dense to the vehicle. ``service.Gateway``
is the self-contained component with ``start``/``stop`` that the composition root runs.
"""

from msf_gcs.gateway.broker import BrokeredMission, BrokerOptions, MissionBroker
from msf_gcs.gateway.checks import ItemChecks
from msf_gcs.gateway.endpoints import Endpoint, open_endpoint, parse_endpoint
from msf_gcs.gateway.legs import DenseMission, Leg, build_dense, legs_of
from msf_gcs.gateway.planning import LegPlan, plan_leg, plan_legs, verify_dense
from msf_gcs.gateway.service import Gateway, GatewaySettings

__all__ = [
    "BrokerOptions",
    "BrokeredMission",
    "DenseMission",
    "Endpoint",
    "Gateway",
    "GatewaySettings",
    "ItemChecks",
    "Leg",
    "LegPlan",
    "MissionBroker",
    "build_dense",
    "legs_of",
    "open_endpoint",
    "parse_endpoint",
    "plan_leg",
    "plan_legs",
    "verify_dense",
]
