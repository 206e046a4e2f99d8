"""``GET /v1/events``: everything that happened (plans stored, upload progress, flight states, vehicle commands and
STATUSTEXT). With ``Accept: text/event-stream`` a server-sent event stream, resumable from ``Last-Event-ID`` (the
event's row id); otherwise one JSON page (``after``, ``limit``)."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import JSONResponse, StreamingResponse

from msf_gcs.api.deps import Read, ServicesDep
from msf_gcs.api.problems import ApiProblem
from msf_gcs.api.schemas.vehicle import EventList
from msf_gcs.api.services import Services

__all__ = ["router"]

router = APIRouter(prefix="/v1/events", tags=["events"])

_KEEPALIVE_S = 15.0


def _resume_from(after: int, last_event_id: str | None) -> int:
    if last_event_id is None:
        return after
    if not last_event_id.strip().isdigit():
        raise ApiProblem(
            422,
            "validation",
            "Last-Event-ID: must be an event id (a non-negative integer)",
            errors=[{"parameter": "Last-Event-ID", "in": "header", "detail": "not an event id"}],
        )
    return max(after, int(last_event_id.strip()))


async def _stream(services: Services, request: Request, after: int) -> AsyncIterator[str]:
    yield "retry: 1000\n\n"
    last = after
    while not await request.is_disconnected():
        rows = await services.events.after(last, limit=200)
        for row in rows:
            last = row.id
            yield f"id: {row.id}\nevent: {row.kind}\ndata: {json.dumps(row.to_dict(), allow_nan=False)}\n\n"
        if not rows:
            await services.events.wait(_KEEPALIVE_S)
            if services.events.last_id <= last:
                yield ": keep-alive\n\n"


@router.get(
    "",
    operation_id="listEvents",
    response_model=None,
    responses={
        200: {
            "model": EventList,
            "content": {"text/event-stream": {"schema": {"type": "string"}}},
            "description": "a JSON page, or an event stream for Accept: text/event-stream",
        }
    },
)
async def list_events(
    request: Request,
    services: ServicesDep,
    _: Read,
    after: Annotated[int, Query(ge=0, le=2**62)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    last_event_id: Annotated[str | None, Header(max_length=24)] = None,
) -> JSONResponse | StreamingResponse:
    start = _resume_from(after, last_event_id)
    if "text/event-stream" in request.headers.get("accept", ""):
        return StreamingResponse(
            _stream(services, request, start),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )
    rows = await services.events.after(start, limit=limit)
    page = EventList(items=[r.to_dict() for r in rows], last_id=rows[-1].id if rows else start)  # type: ignore[misc]
    return JSONResponse(page.model_dump())
