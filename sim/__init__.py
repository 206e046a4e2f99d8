"""A MAVLink-speaking kinematic quadrotor that plays a PX4 autopilot (pymavlink, numpy, pymap3d only).

``Simulator`` serves one vehicle on MAVLink links; ``Autopilot`` is its sans-I/O core around the pure
``vehicle.step``; ``read_scenario`` is the simulator's own ``msf-scenario/1`` reader.
"""

from sim.autopilot import Autopilot
from sim.runner import Simulator
from sim.scenario import SimScenario, read_scenario
from sim.transport import LinkSpec, parse_url
from sim.vehicle import Command, VehicleParams, VehicleState, step

__all__ = [
    "Autopilot",
    "Command",
    "LinkSpec",
    "SimScenario",
    "Simulator",
    "VehicleParams",
    "VehicleState",
    "parse_url",
    "read_scenario",
    "step",
]
