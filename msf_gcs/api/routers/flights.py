"""``/v1/flights``: fly a plan (mode ``mission``: the uploaded mission; ``offboard-apf``: the APF avoidance loop of
``msf-gcs fly``), its state, recorded track (ENU about the plan's home, 5 Hz, with the ADS-B movers), events, a live
track WebSocket, and abort (Hold, then RTL)."""

from __future__ import annotations

import asyncio
import json
import math
from typing import Annotated, Any

from fastapi import APIRouter, Query, Response, WebSocket, WebSocketDisconnect

from msf_gcs.api.deps import Fly, Read, ServicesDep, check_access
from msf_gcs.api.problems import ApiProblem, problem_responses
from msf_gcs.api.routers.vehicles import MAX_RATE_HZ, ensure_idle, flyable_plan, vehicle_or_404
from msf_gcs.api.schemas.vehicle import EventList, FlightOut, FlightRequest, TrackOut
from msf_gcs.api.services import Services
from msf_gcs.flights import ENDED

__all__ = ["router"]

router = APIRouter(prefix="/v1/flights", tags=["flights"])

_TRACK_FIELDS = ("t_ms", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "yaw_deg", "mode", "armed")


def _point(row: dict[str, Any]) -> dict[str, Any]:
    """One track point; ``movers`` (the ADS-B tracks then, by callsign) parsed from its stored JSON text."""
    movers = row.get("movers")
    if isinstance(movers, str):
        movers = json.loads(movers)
    return {**{k: row[k] for k in _TRACK_FIELDS}, "movers": movers or {}}


async def _flight_row(services: Services, flight_id: str) -> dict[str, Any]:
    row = await asyncio.to_thread(services.store.get_flight, flight_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no flight {flight_id!r}")
    return row


def _flight_out(services: Services, row: dict[str, Any]) -> FlightOut:
    live = services.flights.flights.get(row["id"])
    state = row["state"] if live is None else live.state
    summary = json.loads(row["summary"]) if live is None or row["ended_at"] else dict(live.summary)
    return FlightOut(
        id=row["id"],
        vehicle_sysid=row["vehicle_sysid"],
        plan_id=row["plan_id"],
        mission_id=row["mission_id"],
        mode=row["mode"],
        state=state,
        summary=summary,
        created_at=row["created_at"],
        ended_at=row["ended_at"],
    )


@router.post(
    "",
    status_code=202,
    operation_id="createFlight",
    responses={
        202: {"model": FlightOut, "description": "flight started; poll Location"},
        **problem_responses(404, 409, 422, 503),
    },
)
async def create_flight(body: FlightRequest, services: ServicesDep, _: Fly) -> Response:
    vehicle = vehicle_or_404(services, body.vehicle)
    plan_doc = await flyable_plan(services, body.plan_id)
    ensure_idle(vehicle)
    flight = await services.flights.fly(vehicle, body.plan_id, plan_doc, body.mode)
    row = await _flight_row(services, flight.id)
    location = f"/v1/flights/{flight.id}"
    return Response(
        _flight_out(services, row).model_dump_json(),
        status_code=202,
        media_type="application/json",
        headers={"Location": location, "Retry-After": "1"},
    )


@router.get("/{flight_id}", response_model=FlightOut, operation_id="getFlight", responses=problem_responses(404))
async def get_flight(flight_id: str, services: ServicesDep, _: Read) -> FlightOut:
    return _flight_out(services, await _flight_row(services, flight_id))


@router.get(
    "/{flight_id}/track", response_model=TrackOut, operation_id="getFlightTrack", responses=problem_responses(404)
)
async def get_track(flight_id: str, services: ServicesDep, _: Read) -> TrackOut:
    await _flight_row(services, flight_id)
    rows = await asyncio.to_thread(services.store.get_track, flight_id)
    live = services.flights.flights.get(flight_id)
    if live is not None:  # running, or just ended with its last batch not yet committed
        stored = {r["t_ms"] for r in rows}
        rows = rows + [p for p in live.track if p["t_ms"] not in stored]
    return TrackOut(flight_id=flight_id, frame="ENU", points=[_point(r) for r in rows])


@router.get(
    "/{flight_id}/events", response_model=EventList, operation_id="getFlightEvents", responses=problem_responses(404)
)
async def get_flight_events(
    flight_id: str,
    services: ServicesDep,
    _: Read,
    after: Annotated[int, Query(ge=0)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 500,
) -> EventList:
    await _flight_row(services, flight_id)
    rows = await services.events.after(after, limit=limit, flight_id=flight_id)
    return EventList(items=[r.to_dict() for r in rows], last_id=rows[-1].id if rows else after)  # type: ignore[misc]


@router.post(
    "/{flight_id}/abort",
    status_code=202,
    operation_id="abortFlight",
    responses={202: {"model": FlightOut, "description": "aborted"}, **problem_responses(404, 409)},
)
async def abort_flight(flight_id: str, services: ServicesDep, _: Fly) -> Response:
    row = await _flight_row(services, flight_id)
    live = services.flights.flights.get(flight_id)
    if live is None or live.state in ENDED:
        raise ApiProblem(409, "flight-ended", f"flight {flight_id} is {row['state'] if live is None else live.state}")
    await services.flights.abort(live)
    out = _flight_out(services, await _flight_row(services, flight_id))
    return Response(
        out.model_dump_json(),
        status_code=202,
        media_type="application/json",
        headers={"Location": f"/v1/flights/{flight_id}"},
    )


@router.websocket("/{flight_id}/track/ws")
async def track_ws(
    websocket: WebSocket,
    flight_id: str,
    rate_hz: Annotated[float, Query()] = 10.0,
    api_key: Annotated[str | None, Query()] = None,
) -> None:
    """The live position (ENU about the plan's home) at ``rate_hz`` <= 50 while the flight runs, then close 1000."""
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
    live = services.flights.flights.get(flight_id)
    try:
        while live is not None and live.state not in ENDED:
            point = live.enu()
            if point is not None:
                await websocket.send_text(json.dumps({"state": live.state, **point}, allow_nan=False))
            await asyncio.sleep(1.0 / rate_hz)
        await websocket.send_text(json.dumps({"state": live.state if live else "unknown", "done": True}))
        await websocket.close(code=1000)
    except (WebSocketDisconnect, RuntimeError):
        return
