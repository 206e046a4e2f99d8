"""Vehicles, commands, mission uploads and flights at the HTTP edge."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "CommandRequest",
    "CommandResult",
    "EventList",
    "FlightOut",
    "FlightRequest",
    "MissionOut",
    "MissionRequest",
    "TrackOut",
    "VehicleList",
    "VehicleOut",
]


class VehicleOut(BaseModel):
    model_config = ConfigDict(extra="allow")

    sysid: int | None
    url: str
    connected: bool
    busy_with: str | None
    mode: str
    armed: bool


class VehicleList(BaseModel):
    items: list[VehicleOut]


class CommandRequest(BaseModel):
    """``takeoff`` takes ``alt_amsl_m`` (default: the vehicle's takeoff altitude)."""

    model_config = ConfigDict(extra="forbid")

    name: Literal["arm", "disarm", "takeoff", "land", "rtl", "hold"]
    alt_amsl_m: float | None = Field(default=None, ge=-500, le=10_000)


class CommandResult(BaseModel):
    name: str
    mav_result: int
    result_name: str


class MissionRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    plan_id: str = Field(min_length=1, max_length=64)


class MissionOut(BaseModel):
    id: str
    vehicle_sysid: int
    plan_id: str | None
    state: Literal["queued", "uploading", "succeeded", "failed"]
    progress: dict[str, int]
    stats: dict[str, Any]
    problem: dict[str, Any] | None
    created_at: str
    finished_at: str | None


class FlightRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    vehicle: int = Field(ge=1, le=255, description="the vehicle's MAVLink system id")
    plan_id: str = Field(min_length=1, max_length=64)
    mode: Literal["mission", "offboard-apf"] = "mission"


class FlightOut(BaseModel):
    id: str
    vehicle_sysid: int
    plan_id: str
    mission_id: str | None
    mode: str
    state: Literal["created", "uploading", "arming", "airborne", "landing", "landed", "aborted", "preempted", "failed"]
    summary: dict[str, Any]
    created_at: str
    ended_at: str | None


class TrackOut(BaseModel):
    flight_id: str
    frame: Literal["ENU"]
    points: list[dict[str, Any]]


class EventOut(BaseModel):
    id: int
    ts: str
    kind: str
    vehicle_sysid: int | None
    flight_id: str | None
    payload: dict[str, Any]


class EventList(BaseModel):
    items: list[EventOut]
    last_id: int
