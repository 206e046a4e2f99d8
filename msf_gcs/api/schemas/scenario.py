"""The ``msf-scenario/1`` shape for OpenAPI (``scenarios/README.md``).

These models *describe* the body; the verdict on a body is ``planners.load_scenario``'s alone (one definition of a
valid scenario), so the routes validate the raw document with it and never with these models.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from planners.scenario import MAX_COORD_M, MIN_RESOLUTION_M

__all__ = ["ScenarioDoc", "ScenarioSummary"]

Coord = Annotated[float, Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]  # every number: planners.scenario.MAX_COORD_M
Size = Annotated[float, Field(ge=0, le=MAX_COORD_M)]
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]
Vec2 = Annotated[list[Coord], Field(min_length=2, max_length=2)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BoundsDoc(_Strict):
    min: Vec3
    max: Vec3


class HomeDoc(_Strict):
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    alt_amsl_m: float = 0.0


class VehicleDoc(_Strict):
    radius_m: float = Field(default=0.3, ge=0)
    safety_margin_m: float = Field(default=0.2, ge=0)
    cruise_speed_mps: float = Field(default=2.0, gt=0)
    max_speed_mps: float = Field(default=5.0, gt=0)
    min_speed_mps: float = Field(default=0.0, ge=0)
    max_accel_mps2: float = Field(default=3.0, gt=0)
    max_yaw_rate_dps: float = Field(default=90.0, gt=0)
    max_turn_deg: float = Field(default=90.0, ge=1, le=180)
    max_pitch_deg: float = Field(default=45.0, ge=0.1, le=90)


class BoxDoc(_Strict):
    type: Literal["box"]
    min: Vec3
    max: Vec3


class CylinderDoc(_Strict):
    type: Literal["cylinder"]
    center: Vec2
    radius: Size
    z_min: Coord
    z_max: Coord


class SphereDoc(_Strict):
    type: Literal["sphere"]
    center: Vec3
    radius: Size


class MotionDoc(BaseModel):
    """``circle`` (needs the obstacle's ``center``), ``line``, ``waypoints`` or ``erratic``; the other fields per
    type are in ``scenarios/README.md`` (and checked by ``load_scenario``)."""

    model_config = ConfigDict(extra="allow")

    type: Literal["circle", "line", "waypoints", "erratic"]


class DynamicObstacleDoc(_Strict):
    id: str = Field(max_length=8)
    radius_m: float = Field(gt=0)
    center: Vec3 | None = None
    motion: MotionDoc


class TrafficDoc(_Strict):
    """How moving obstacles are reported as ADS-B traffic by the simulator."""

    rate_hz: float = Field(default=2.0, gt=0)
    latency_s: float = Field(default=0.0, ge=0)
    pos_sigma_m: float = Field(default=0.0, ge=0)
    vel_sigma_mps: float = Field(default=0.0, ge=0)
    dropout: float = Field(default=0.0, ge=0)
    seed: int = Field(default=0, ge=0)


class ScenarioDoc(_Strict):
    """One ``msf-scenario/1`` document: world, task and vehicle, ENU metres about ``home``."""

    format: Literal["msf-scenario/1"]
    name: str = ""
    note: str = ""
    frame: Literal["ENU"] = "ENU"
    bounds: BoundsDoc
    resolution_m: float = Field(default=1.0, ge=MIN_RESOLUTION_M, le=MAX_COORD_M)
    start: Vec3
    goal: Vec3
    home: HomeDoc
    vehicle: VehicleDoc | None = None
    obstacles: list[Annotated[BoxDoc | CylinderDoc | SphereDoc, Field(discriminator="type")]] = []
    dynamic_obstacles: list[DynamicObstacleDoc] = []
    traffic: TrafficDoc | None = None


class ScenarioSummary(BaseModel):
    id: str
    name: str
    sha256: str
    created_at: str


class ScenarioList(BaseModel):
    items: list[ScenarioSummary]
    next_cursor: str | None
