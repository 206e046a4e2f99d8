"""The application factory and its lifespan (the composition root of the service).

``create_app(settings)`` wires the routers, the JSON edge and the problem handlers; the lifespan opens and migrates
the database, starts and warms the planning pool, opens the vehicle links through the link factory, and on
shutdown (SIGINT/SIGTERM reach it through uvicorn) stops all of it in reverse order.
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib.util
import logging
from collections.abc import AsyncIterator, Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel

from msf_gcs import __version__
from msf_gcs.api.edge import JsonEdge
from msf_gcs.api.gateway_hooks import BrokeredMissions, build_gateway
from msf_gcs.api.problems import PROBLEM_TYPE, Problem, install_problem_handlers, problem_responses
from msf_gcs.api.routers import events, flights, health, missions, plans, scenarios, vehicles, views
from msf_gcs.api.schemas.plan import PlanDoc, PlanRequestDoc
from msf_gcs.api.schemas.scenario import ScenarioDoc
from msf_gcs.api.security import KeyChecker, RateLimiter
from msf_gcs.api.services import Services
from msf_gcs.compute import PlanningPool, process_executor
from msf_gcs.compute.pool import shared_store_url
from msf_gcs.events import EventHub
from msf_gcs.flights import FlightManager
from msf_gcs.settings import Settings
from msf_gcs.store import Store, migrate, open_engine
from msf_gcs.vehicles import LinkFactory, VehicleManager, link_config, open_vehicle_link, watch_statustext

__all__ = ["create_app"]

_log = logging.getLogger(__name__)

ExecutorFactory = Callable[[int], Executor]
_DOCUMENTED_BODIES: tuple[type[BaseModel], ...] = (ScenarioDoc, PlanRequestDoc, PlanDoc)
_COMMON_PROBLEMS = problem_responses(400, 401, 403, 413, 415, 429)


def _static_dir(package: str, sub: str) -> Path | None:
    """A data folder of an installed package, found without importing it."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations))) / sub
    return folder if folder.is_dir() else None


def _openapi(app: FastAPI) -> Callable[[], dict[str, Any]]:
    def build() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            models: tuple[type[BaseModel], ...] = (*_DOCUMENTED_BODIES, Problem)
            for model in models:
                body = model.model_json_schema(ref_template="#/components/schemas/{model}")
                components.update(body.pop("$defs", {}))
                components[model.__name__] = body
            _problems_everywhere(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    return build


def _problems_everywhere(schema: dict[str, Any]) -> None:
    """Every error answer is ``application/problem+json`` (FastAPI documents its 422 as plain JSON)."""
    problem = {PROBLEM_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}}
    for operations in schema.get("paths", {}).values():
        for operation in operations.values():
            for status, response in operation.get("responses", {}).items():
                if str(status)[0] in "45":
                    response["content"] = problem
    for unused in ("HTTPValidationError", "ValidationError"):
        schema["components"]["schemas"].pop(unused, None)


def _warm_flight_kernels() -> None:
    from msf_gcs.compute.pool import warm_worker
    from planners.apf_kernels import warm_up

    warm_up()
    warm_worker()


async def _startup(services: Services) -> None:
    settings = services.settings
    await services.pool.warm()
    _log.info("planning pool warm: %d workers", services.pool.workers)
    await services.vehicles.start()
    if settings.vehicles:  # offboard flights: the avoider's kernels, and the planner's for its re-plans (they run
        # in the flight's thread, in this process), loaded now: not in the middle of a flight, holding the GIL
        await asyncio.to_thread(_warm_flight_kernels)
    if settings.scenario:
        from msf_gcs.api.validation import check_scenario
        from planners import load_scenario, scenario_to_dict

        document = scenario_to_dict(load_scenario(settings.scenario))
        check_scenario(document, limits=settings.lattice_limits)
        row, _ = await asyncio.to_thread(services.store.put_scenario, document)
        services.extras["default_scenario_id"] = row["id"]


def _lifespan(
    settings: Settings, executor_factory: ExecutorFactory, link_factory: LinkFactory
) -> Callable[[FastAPI], contextlib.AbstractAsyncContextManager[None]]:
    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        engine = open_engine(settings.db_url)
        await asyncio.to_thread(migrate, engine)
        store = Store(engine)
        executor = executor_factory(settings.workers)
        pool = PlanningPool(
            executor,
            workers=settings.workers,
            queue_bound=settings.queue_bound,
            timeout_s=settings.plan_timeout_s,
            store_url=shared_store_url(engine),
        )
        brokered = BrokeredMissions()
        gateway = build_gateway(settings, executor, brokered) if settings.gcs else None
        manager = VehicleManager(
            settings.vehicles,
            factory=link_factory if gateway is None else gateway.link_factory,
            config=link_config(settings.link_time_scale),
            wait_s=settings.vehicle_timeout_s,
        )
        hub = EventHub(store)
        services = Services(
            settings=settings,
            store=store,
            pool=pool,
            vehicles=manager,
            events=hub,
            keys=KeyChecker(store),
            limiter=RateLimiter(rate_per_s=settings.rate_per_s, burst=settings.rate_burst),
        )
        services.flights = FlightManager(services)
        services.extras["gateway"] = gateway
        brokered.services = services
        manager.on_found = lambda v: hub.publish_soon(
            "vehicle.connected", {"sysid": v.sysid, "url": v.url}, vehicle_sysid=v.sysid
        )
        app.state.services = services
        texts = asyncio.create_task(
            watch_statustext(
                manager,
                lambda v, text: hub.publish_soon(
                    "vehicle.statustext", {"sysid": v.sysid, "text": text}, vehicle_sysid=v.sysid
                ),
            )
        )
        try:
            await _startup(services)
            if gateway is not None:
                await gateway.start()  # after the vehicle manager made the link through gateway.link_factory
            await hub.publish("service.started", {"version": __version__})
            yield
        finally:
            if gateway is not None:
                await gateway.stop()
                await brokered.drain()
            texts.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await texts
            await services.flights.close()
            await hub.drain()
            await manager.close()
            await asyncio.to_thread(pool.shutdown)
            engine.dispose()
            _log.info("stopped")

    return lifespan


def create_app(
    settings: Settings,
    *,
    executor_factory: ExecutorFactory = process_executor,
    link_factory: LinkFactory = open_vehicle_link,
) -> FastAPI:
    """The service. ``executor_factory(workers)`` gives the planning executor (default: a warm spawned process pool;
    the Dask seam plugs in here); ``link_factory(url, config)`` opens each vehicle link (the gateway plugs in here)."""
    app = FastAPI(
        title="msf-gcs",
        version=__version__,
        description="MAVLink mission planner for quadrotors: plans (MSF-MTPO), missions, flights, events.",
        lifespan=_lifespan(settings, executor_factory, link_factory),
        docs_url=None,
        redoc_url=None,
        responses=_COMMON_PROBLEMS,
    )
    install_problem_handlers(app)
    for module in (health, scenarios, plans, vehicles, missions, flights, events, views):
        app.include_router(module.router)
    app.openapi = _openapi(app)  # type: ignore[method-assign]
    _mount_docs(app)
    app.add_middleware(plans.PlanFastPath)  # inside the edge (added first): it reads the body the edge parsed
    app.add_middleware(JsonEdge, max_body_bytes=settings.max_body_bytes)
    return app


def _mount_docs(app: FastAPI) -> None:
    """Swagger UI from the ``fastapi-offline`` package's files (FastAPI's default loads them from a CDN)."""
    assets = _static_dir("fastapi_offline", "static")
    if assets is None:
        return
    app.mount("/static/docs", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url="/openapi.json",
            title="msf-gcs API",
            swagger_js_url="/static/docs/swagger-ui-bundle.js",
            swagger_css_url="/static/docs/swagger-ui.css",
            swagger_favicon_url="/static/docs/favicon.png",
            swagger_ui_parameters={"validatorUrl": None},
        )
