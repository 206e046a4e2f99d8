"""The pure planning core of msf-gcs: scenario model, world model, searches and the MSF-MTPO pipeline.

numpy, scipy and numba only: no I/O beyond reading a scenario file, no printing, no plotting.
"""

from planners.apf import ApfCommand, ApfEvent, ApfMode, ApfParams, ApfState, ApfWorld, OwnState, ReplanRequest, Tracks
from planners.apf_replan import replan
from planners.metrics import PathMetrics, normalised_costs
from planners.pipeline import PIPELINES, PLANNERS, PipelineParams, PlanResult, PlanStatus, plan, plan_baseline
from planners.scenario import (
    Bounds,
    Box,
    Cylinder,
    DynamicObstacle,
    Home,
    Obstacle,
    Scenario,
    Sphere,
    Traffic,
    VehicleLimits,
    load_scenario,
    scenario_to_dict,
)

__all__ = [
    "PIPELINES",
    "PLANNERS",
    "ApfCommand",
    "ApfEvent",
    "ApfMode",
    "ApfParams",
    "ApfState",
    "ApfWorld",
    "Bounds",
    "Box",
    "Cylinder",
    "DynamicObstacle",
    "Home",
    "Obstacle",
    "OwnState",
    "PathMetrics",
    "PipelineParams",
    "PlanResult",
    "PlanStatus",
    "ReplanRequest",
    "Scenario",
    "Sphere",
    "Tracks",
    "Traffic",
    "VehicleLimits",
    "load_scenario",
    "normalised_costs",
    "plan",
    "plan_baseline",
    "replan",
    "scenario_to_dict",
]
