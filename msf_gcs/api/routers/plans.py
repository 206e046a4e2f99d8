"""``/v1/plans``: synchronous planning (201 + Location; a failed attempt is stored too and answered 422 with the
``PlanStatus`` as problem type), reading plans back byte for byte, and their missions in three formats."""

from __future__ import annotations

import asyncio
import dataclasses
import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from msf_gcs.api.body import field_pointer, json_body, model_from, openapi_body
from msf_gcs.api.deps import Plan, Read, ServicesDep, check_access
from msf_gcs.api.problems import ApiProblem, problem_answer, problem_responses
from msf_gcs.api.schemas.plan import PlanList, PlanRequestDoc, PlanRequestIn, PlanSummary
from msf_gcs.api.services import Services
from msf_gcs.api.validation import check_scenario
from msf_gcs.compute import PlanJob, PlanOutcome, PoolBusy, PoolTimeout
from msf_gcs.mission_json import mission_document
from msf_gcs.store import sha256_text
from msf_gcs.store.ids import new_id
from planners import PIPELINES
from vehicle_link import MissionOptions, PlanFileError, plan_from_dict, plan_to_mission, to_qgc_plan_text, to_wpl_text

__all__ = ["PlanFastPath", "plan_answer", "router"]

router = APIRouter(prefix="/v1/plans", tags=["plans"])

_PLAN = {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/PlanDoc"}}}}
MissionFormat = Literal["items", "qgc-plan", "wpl"]


def problem_slug(status: str) -> str:
    return status.replace("_", "-")


async def _scenario_row(services: Services, request: PlanRequestIn) -> dict[str, Any]:
    if request.scenario_id is not None:
        found = services.scenario_cache.get(request.scenario_id)
        if found is None:
            found = await asyncio.to_thread(services.store.get_scenario, request.scenario_id)
            if found is not None:
                services.scenario_cache.put(request.scenario_id, found)
        if found is None:
            detail = f"no scenario {request.scenario_id!r}"
            raise ApiProblem(
                422,
                "unknown-scenario",
                f"/scenario_id: {detail}",
                errors=[{"pointer": "/scenario_id", "detail": detail}],
            )
        return found
    _scenario, document = check_scenario(request.scenario, ("scenario",), limits=services.settings.lattice_limits)
    row, created = await asyncio.to_thread(services.store.put_scenario, document)
    if created:
        await services.events.publish("scenario.stored", {"scenario_id": row["id"], "name": row["name"]})
    return row


def _overrides(request: PlanRequestIn) -> dict[str, Any]:
    overrides = request.params.overrides()
    if not overrides:  # the registered defaults are valid: no need to build and check a copy per request
        return overrides
    try:
        dataclasses.replace(PIPELINES[request.planner], **overrides)
    except ValueError as error:
        field, _, detail = str(error).partition(": ")
        where = field_pointer(field, ("params",))
        raise ApiProblem(
            422, "invalid-params", f"{where}: {detail}", errors=[{"pointer": where, "detail": detail}]
        ) from None
    return overrides


async def _plan(
    services: Services, row: dict[str, Any], planner: str, overrides: dict[str, Any], plan_id: str
) -> tuple[PlanJob, PlanOutcome]:
    settings = services.settings
    job = PlanJob(
        scenario_sha256=row["sha256"],
        scenario_json=row["body"],
        planner=planner,
        params=overrides,
        budget_s=settings.plan_budget_s,
        max_lattice_nodes=settings.max_lattice_nodes,
        max_lattice_bytes=settings.max_lattice_bytes,
        plan_id=plan_id,
        scenario_id=row["id"],
    )
    try:
        return job, await services.pool.plan(job)
    except PoolBusy as busy:
        retry = str(busy.retry_after_s)
        raise ApiProblem(
            503,
            "planning-queue-full",
            f"{busy.in_flight} plans in flight; retry",
            headers={"Retry-After": retry},
            retry_after_s=busy.retry_after_s,
        ) from None
    except ValueError as error:  # a stored scenario over lattice limits lowered since it was stored
        field, _, detail = str(error).partition(": ")
        where = field_pointer(field, ("scenario",))
        raise ApiProblem(
            422, "scenario-too-large", f"{where}: {detail}", errors=[{"pointer": where, "detail": detail}]
        ) from None
    except PoolTimeout as late:
        raise ApiProblem(503, "planning-timeout", str(late), headers={"Retry-After": "1"}, retry_after_s=1) from None


@router.post(
    "",
    status_code=201,
    operation_id="createPlan",
    openapi_extra=openapi_body(PlanRequestDoc),
    responses={201: {**_PLAN, "description": "an exact plan"}, **problem_responses(422, 503)},
)
async def create_plan(request: Request, services: ServicesDep, _: Plan) -> Response:
    return await plan_answer(services, json_body(request))


async def plan_answer(services: Services, body: Any) -> Response:
    """The answer to ``POST /v1/plans`` with this JSON body (after the key's check), or :class:`ApiProblem`."""
    plan_request = model_from(PlanRequestIn, body)
    overrides = _overrides(plan_request)
    row = await _scenario_row(services, plan_request)
    plan_id = new_id()
    job, outcome = await _plan(services, row, plan_request.planner, overrides, plan_id)
    if outcome.stored is not None:  # the worker stored it before it answered (PlanningPool.store_url)
        text, stored = outcome.stored
    else:
        text, stored = await asyncio.to_thread(services.store.put_plan_document, outcome.to_store(job))
    services.events.announce(stored)
    location = f"/v1/plans/{plan_id}"
    if outcome.status != "exact":
        raise ApiProblem(
            422,
            problem_slug(outcome.status),
            f"planning ended with status {outcome.status!r}",
            title="No flyable plan",
            plan_id=plan_id,
            plan_status=outcome.status,
            plan_href=location,
            violations=list(outcome.violations),
        )
    etag = sha256_text(text)
    return Response(
        text, status_code=201, media_type="application/json", headers={"Location": location, "ETag": f'"{etag}"'}
    )


class PlanFastPath:
    """ASGI middleware just inside the JSON edge: ``POST /v1/plans`` with a parsed body goes straight to
    :func:`plan_answer` after the same key, scope and rate check as the route's dependency (:func:`check_access`),
    without FastAPI's routing and per-request dependency resolution (about 0.15 ms of the event loop's time per
    plan, measured in ``benchmarks/results/serve-latency``). Its problems are rendered as the app's handler
    renders them; any other error goes on to the app's 500 handler. Everything else, and a body the edge did not
    parse, goes to the app (the route documents and serves the same operation)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        state = scope.get("state")
        if (
            scope["type"] != "http"
            or scope["method"] != "POST"
            or scope["path"] != "/v1/plans"
            or not state
            or "json_body" not in state
        ):
            await self.app(scope, receive, send)
            return
        services: Services = scope["app"].state.services
        client = scope.get("client")
        try:
            await check_access(
                services, Headers(scope=scope).get("x-api-key") or None, "plan", client[0] if client else "unknown"
            )
            response = await plan_answer(services, state["json_body"])
        except ApiProblem as problem:
            response = problem_answer(problem, scope["path"])
        await response(scope, receive, send)


@router.get("", response_model=PlanList, operation_id="listPlans")
async def list_plans(
    services: ServicesDep,
    _: Read,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    cursor: Annotated[str | None, Query(max_length=64)] = None,
    scenario_id: Annotated[str | None, Query(max_length=64)] = None,
) -> PlanList:
    rows = await asyncio.to_thread(services.store.list_plans, limit=limit, after=cursor, scenario_id=scenario_id)
    items = [PlanSummary(**r) for r in rows]
    return PlanList(items=items, next_cursor=items[-1].id if len(items) == limit else None)


async def stored_plan(services: Services, plan_id: str) -> dict[str, Any]:
    row = await asyncio.to_thread(services.store.get_plan, plan_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no plan {plan_id!r}")
    return row


@router.get("/{plan_id}", operation_id="getPlan", responses={200: _PLAN, **problem_responses(404)})
async def get_plan(plan_id: str, services: ServicesDep, _: Read) -> Response:
    row = await stored_plan(services, plan_id)
    etag = sha256_text(row["body"])
    return Response(row["body"], media_type="application/json", headers={"ETag": f'"{etag}"'})


_MISSION_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "the plan's mission (items: msf-mission/1 JSON; qgc-plan: QGroundControl .plan; wpl: text)",
        "content": {"application/json": {"schema": {"type": "object"}}, "text/plain": {"schema": {"type": "string"}}},
    },
    **problem_responses(404, 409),
}


@router.get("/{plan_id}/mission", operation_id="getPlanMission", responses=_MISSION_RESPONSES)
async def get_plan_mission(
    plan_id: str, services: ServicesDep, _: Read, format: Annotated[MissionFormat, Query()] = "items"
) -> Response:
    row = await stored_plan(services, plan_id)
    try:
        plan = plan_from_dict(json.loads(row["body"]))
    except PlanFileError as error:
        raise ApiProblem(409, "plan-not-flyable", str(error)) from None
    reason = plan.unflyable_reason()
    if reason is not None:
        raise ApiProblem(409, "plan-not-flyable", reason)
    items = plan_to_mission(plan, MissionOptions())
    if format == "wpl":
        return Response(to_wpl_text(items), media_type="text/plain")
    if format == "qgc-plan":
        return Response(to_qgc_plan_text(plan, items), media_type="application/json")
    return Response(json.dumps(mission_document(items), allow_nan=False), media_type="application/json")
