"""``/v1/vehicles``: state, a telemetry WebSocket, commands (answered with the vehicle's MAV_RESULT) and mission
uploads (202 + Location ``/v1/missions/{id}``)."""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import APIRouter, Query, Response, WebSocket, WebSocketDisconnect

from msf_gcs.api.deps import Fly, Read, ServicesDep, check_access
from msf_gcs.api.problems import ApiProblem, problem_responses
from msf_gcs.api.schemas.vehicle import CommandRequest, CommandResult, MissionRequest, VehicleList, VehicleOut
from msf_gcs.api.services import Services
from msf_gcs.vehicles import Vehicle, snapshot_dict
from vehicle_link import (
    CommandError,
    CommandOutcome,
    CommandTimeout,
    LinkError,
    LinkLost,
    PlanFileError,
    plan_from_dict,
)

__all__ = ["ensure_idle", "flyable_plan", "router", "vehicle_or_404"]

router = APIRouter(prefix="/v1/vehicles", tags=["vehicles"])

MAX_RATE_HZ = 50.0
_RESULT_NAMES = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}


def vehicle_or_404(services: Services, sysid: int) -> Vehicle:
    vehicle = services.vehicles.get(sysid)
    if vehicle is None:
        raise ApiProblem(404, "not-found", f"no vehicle with system id {sysid}")
    return vehicle


def ensure_idle(vehicle: Vehicle) -> None:
    if vehicle.busy_with is not None:
        raise ApiProblem(
            409,
            "vehicle-busy",
            f"vehicle {vehicle.sysid} is busy with {vehicle.busy_with}",
            busy_with=vehicle.busy_with,
        )
    if not vehicle.connected:
        raise ApiProblem(503, "link-lost", f"vehicle {vehicle.sysid}: no heartbeat", headers={"Retry-After": "1"})


@router.get("", response_model=VehicleList, operation_id="listVehicles")
async def list_vehicles(services: ServicesDep, _: Read) -> VehicleList:
    return VehicleList(items=[VehicleOut(**v.describe()) for v in services.vehicles.vehicles if v.sysid is not None])


@router.get("/{sysid}", response_model=VehicleOut, operation_id="getVehicle", responses=problem_responses(404))
async def get_vehicle(sysid: int, services: ServicesDep, _: Read) -> VehicleOut:
    return VehicleOut(**vehicle_or_404(services, sysid).describe())


@router.post(
    "/{sysid}/commands",
    response_model=CommandResult,
    operation_id="commandVehicle",
    responses=problem_responses(404, 409, 422, 503, 504),
)
async def command_vehicle(sysid: int, body: CommandRequest, services: ServicesDep, _: Fly) -> CommandResult:
    link = vehicle_or_404(services, sysid).link
    actions: dict[str, Callable[[], Awaitable[CommandOutcome]]] = {
        "arm": link.arm,
        "disarm": link.disarm,
        "land": link.land,
        "rtl": lambda: link.set_px4_mode("RTL"),
        "hold": lambda: link.set_px4_mode("HOLD"),
        "takeoff": lambda: link.takeoff(alt_amsl_m=math.nan if body.alt_amsl_m is None else body.alt_amsl_m),
    }
    try:
        outcome = await actions[body.name]()
    except CommandTimeout as error:
        raise ApiProblem(504, "vehicle-timeout", str(error)) from None
    except CommandError as error:
        raise ApiProblem(
            409,
            "command-denied",
            str(error),
            mav_result=error.result,
            result_name=_RESULT_NAMES.get(error.result, str(error.result)),
        ) from None
    except LinkLost as error:
        raise ApiProblem(503, "link-lost", str(error), headers={"Retry-After": "1"}) from None
    except LinkError as error:
        raise ApiProblem(503, "link-error", str(error), headers={"Retry-After": "1"}) from None
    await services.events.publish(
        "vehicle.command", {"sysid": sysid, "name": body.name, "mav_result": outcome.result}, vehicle_sysid=sysid
    )
    return CommandResult(name=body.name, mav_result=outcome.result, result_name=_RESULT_NAMES.get(outcome.result, "?"))


@router.post(
    "/{sysid}/missions",
    status_code=202,
    operation_id="uploadMission",
    responses={202: {"description": "upload started; poll Location"}, **problem_responses(404, 409, 422, 503)},
)
async def upload_mission(sysid: int, body: MissionRequest, services: ServicesDep, _: Fly) -> Response:
    vehicle = vehicle_or_404(services, sysid)
    plan_doc = await flyable_plan(services, body.plan_id)
    ensure_idle(vehicle)
    live = await services.flights.upload(vehicle, body.plan_id, plan_doc)
    location = f"/v1/missions/{live.id}"
    return Response(
        json.dumps({"id": live.id, "href": location}),
        status_code=202,
        media_type="application/json",
        headers={"Location": location, "Retry-After": "1"},
    )


async def flyable_plan(services: Services, plan_id: str) -> dict[str, object]:
    """The stored plan document, or 422 (unknown id, or not an exact plan without violations)."""
    row = await asyncio.to_thread(services.store.get_plan, plan_id)
    if row is None:
        raise ApiProblem(
            422,
            "unknown-plan",
            f"/plan_id: no plan {plan_id!r}",
            errors=[{"pointer": "/plan_id", "detail": "unknown plan"}],
        )
    document: dict[str, object] = json.loads(row["body"])
    try:
        reason = plan_from_dict(document).unflyable_reason()
    except PlanFileError as error:
        reason = str(error)
    if reason is not None:
        raise ApiProblem(
            422, "plan-not-flyable", f"/plan_id: {reason}", errors=[{"pointer": "/plan_id", "detail": reason}]
        )
    return document


@router.websocket("/{sysid}/telemetry/ws")
async def telemetry_ws(
    websocket: WebSocket,
    sysid: int,
    rate_hz: Annotated[float, Query()] = 10.0,
    api_key: Annotated[str | None, Query()] = None,
) -> None:
    """JSON telemetry frames at ``rate_hz`` (at most 50); the key as ``?api_key=`` (browsers cannot set headers)."""
    services: Services = websocket.app.state.services
    await websocket.accept()
    try:
        await check_access(services, api_key or websocket.headers.get("x-api-key"), "read", "ws")
    except ApiProblem as problem:
        await websocket.close(code=1008, reason=(problem.detail or problem.slug)[:120])
        return
    if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
        await websocket.close(code=1008, reason=f"rate_hz must be in (0, {MAX_RATE_HZ:g}]")
        return
    vehicle = services.vehicles.get(sysid)
    if vehicle is None:
        await websocket.close(code=1008, reason=f"no vehicle with system id {sysid}")
        return
    period_s = 1.0 / rate_hz
    next_s = time.monotonic()
    try:
        while True:
            frame = {
                "t_s": round(time.time(), 3),
                "sysid": sysid,
                "connected": vehicle.connected,
                **snapshot_dict(vehicle.link.telemetry),
            }
            await websocket.send_text(json.dumps(frame, allow_nan=False))
            next_s += period_s
            await asyncio.sleep(max(0.0, next_s - time.monotonic()))
    except (WebSocketDisconnect, RuntimeError):
        return
