"""``/v1/scenarios``: store (by content hash), list, read and delete ``msf-scenario/1`` documents."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Query, Request, Response

from msf_gcs.api.body import json_body, openapi_body
from msf_gcs.api.deps import Plan, Read, ServicesDep
from msf_gcs.api.problems import ApiProblem, problem_responses
from msf_gcs.api.schemas.scenario import ScenarioDoc, ScenarioList, ScenarioSummary
from msf_gcs.api.validation import check_scenario

__all__ = ["router"]

router = APIRouter(prefix="/v1/scenarios", tags=["scenarios"])

_SCENARIO = {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/ScenarioDoc"}}}}
Limit = Annotated[int, Query(ge=1, le=500)]
Cursor = Annotated[str | None, Query(max_length=64)]


@router.post(
    "",
    status_code=201,
    operation_id="createScenario",
    openapi_extra=openapi_body(ScenarioDoc),
    responses={
        201: {"model": ScenarioSummary, "description": "stored"},
        200: {"model": ScenarioSummary, "description": "the same scenario was stored before"},
        **problem_responses(422),
    },
)
async def create_scenario(request: Request, services: ServicesDep, _: Plan) -> Response:
    _scenario, document = check_scenario(json_body(request), limits=services.settings.lattice_limits)
    row, created = await asyncio.to_thread(services.store.put_scenario, document)
    summary = ScenarioSummary(id=row["id"], name=row["name"], sha256=row["sha256"], created_at=row["created_at"])
    if created:
        await services.events.publish("scenario.stored", {"scenario_id": row["id"], "name": row["name"]})
    return Response(
        summary.model_dump_json(),
        status_code=201 if created else 200,
        media_type="application/json",
        headers={"Location": f"/v1/scenarios/{row['id']}", "ETag": f'"{row["sha256"]}"'},
    )


@router.get("", response_model=ScenarioList, operation_id="listScenarios")
async def list_scenarios(services: ServicesDep, _: Read, limit: Limit = 50, cursor: Cursor = None) -> ScenarioList:
    rows = await asyncio.to_thread(services.store.list_scenarios, limit=limit, after=cursor)
    items = [ScenarioSummary(**r) for r in rows]
    return ScenarioList(items=items, next_cursor=items[-1].id if len(items) == limit else None)


@router.get("/{scenario_id}", operation_id="getScenario", responses={200: _SCENARIO, **problem_responses(404)})
async def get_scenario(scenario_id: str, services: ServicesDep, _: Read) -> Response:
    row = await asyncio.to_thread(services.store.get_scenario, scenario_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no scenario {scenario_id!r}")
    return Response(row["body"], media_type="application/json", headers={"ETag": f'"{row["sha256"]}"'})


@router.delete("/{scenario_id}", status_code=204, operation_id="deleteScenario", responses=problem_responses(404, 409))
async def delete_scenario(scenario_id: str, services: ServicesDep, _: Plan) -> Response:
    store = services.store
    if await asyncio.to_thread(store.get_scenario, scenario_id) is None:
        raise ApiProblem(404, "not-found", f"no scenario {scenario_id!r}")
    if await asyncio.to_thread(store.scenario_in_use, scenario_id):
        raise ApiProblem(409, "scenario-in-use", f"plans refer to scenario {scenario_id!r}")
    await asyncio.to_thread(store.delete_scenario, scenario_id)
    services.scenario_cache.drop(scenario_id)
    return Response(status_code=204)
