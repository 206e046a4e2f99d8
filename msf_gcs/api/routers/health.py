"""``/healthz`` (the process answers) and ``/readyz`` (database, warm planning pool, vehicle links)."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from pydantic import BaseModel

from msf_gcs.api.deps import ServicesDep

__all__ = ["router"]

router = APIRouter(tags=["health"])


class Health(BaseModel):
    status: str


class Readiness(BaseModel):
    ready: bool
    database: bool
    planning_pool: bool
    vehicles: dict[str, bool]


@router.get("/healthz", response_model=Health, operation_id="healthz")
async def healthz() -> Health:
    return Health(status="ok")


@router.get("/readyz", response_model=Readiness, responses={503: {"model": Readiness}}, operation_id="readyz")
async def readyz(services: ServicesDep) -> JSONResponse:
    try:
        database = await asyncio.to_thread(services.store.ping)
    except Exception:
        database = False
    vehicles = {v.url: v.connected for v in services.vehicles.vehicles}
    ready = database and services.pool.ready and all(vehicles.values())
    body = Readiness(ready=ready, database=database, planning_pool=services.pool.ready, vehicles=vehicles)
    return JSONResponse(body.model_dump(), status_code=200 if ready else 503)
