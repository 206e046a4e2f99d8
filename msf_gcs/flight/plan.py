"""What a flight needs from a plan file: the path, the static world, the frames and the traffic registry.

``FlightPlan.from_document(doc)`` reads an ``msf-plan/1`` object (``msf-gcs plan``'s output): the flyable
``path_enu_m``, the scenario (its static obstacles, bounds and vehicle limits feed the avoider and its re-plans),
``home`` (ADS-B positions are geodetic), and a :class:`~vehicle_link.RadiusRegistry` built from the scenario's
moving obstacles' **ids and radii only** (never their motion: the ground learns motion from ADS-B alone).
Every problem is a ``ValueError`` with one line naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from planners import Scenario, load_scenario
from vehicle_link import Home, PlanFileError, RadiusRegistry, plan_from_dict
from vehicle_link.plan_file import read_plan_document

__all__ = ["FlightPlan"]


@dataclass(frozen=True, kw_only=True, eq=False)
class FlightPlan:
    """A plan ready to fly (ENU metres about ``home``)."""

    path_enu_m: npt.NDArray[np.float64]
    scenario: Scenario  # the static world: moving obstacles removed
    home: Home
    registry: RadiusRegistry
    status: str
    unflyable_reason: str | None
    name: str

    @property
    def goal_enu_m(self) -> npt.NDArray[np.float64]:
        return np.asarray(self.path_enu_m[-1])

    @property
    def length_m(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.path_enu_m, axis=0), axis=1)))

    @classmethod
    def from_file(cls, path: str | Path, *, default_radius_m: float = 1.0) -> FlightPlan:
        return cls.from_document(read_plan_document(path), default_radius_m=default_radius_m)

    @classmethod
    def from_document(cls, doc: Any, *, default_radius_m: float = 1.0) -> FlightPlan:
        try:
            plan = plan_from_dict(doc)
        except PlanFileError as error:
            raise ValueError(str(error)) from None
        try:
            scenario = load_scenario(doc["scenario"])
        except ValueError as error:
            raise ValueError(f"scenario.{error}") from None
        registry = RadiusRegistry({d.id: d.radius_m for d in scenario.dynamic_obstacles}, default_radius_m)
        return cls(
            path_enu_m=np.asarray(plan.path_enu_m, dtype=np.float64),
            scenario=replace(scenario, dynamic_obstacles=()),
            home=plan.home,
            registry=registry,
            status=plan.status,
            unflyable_reason=plan.unflyable_reason(),
            name=plan.scenario_name,
        )
