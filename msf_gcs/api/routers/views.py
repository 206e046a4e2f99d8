"""The browser view: ``/view/plans/{id}`` and ``/view/flights/{id}`` (HTML), their figures as JSON, and the page
assets (``plotly.min.js`` from the installed ``plotly`` package, found without importing it)."""

from __future__ import annotations

import asyncio
import importlib.util
import json
import string
from pathlib import Path
from typing import Any

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

from msf_gcs.api.deps import Read, ServicesDep
from msf_gcs.api.problems import ApiProblem
from msf_gcs.api.services import Services
from msf_gcs.flights import ENDED
from msf_gcs.web import flight_figure, plan_figure
from planners import load_scenario

__all__ = ["plotly_js", "router"]

router = APIRouter(include_in_schema=False)

_STATIC = Path(__file__).resolve().parents[2] / "web" / "static"
_PAGE = string.Template((_STATIC / "view.html").read_text(encoding="utf-8"))


def plotly_js() -> Path | None:
    """``plotly/package_data/plotly.min.js`` of the installed plotly package."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


@router.get("/static/plotly.min.js")
async def plotly_asset() -> FileResponse:
    path = plotly_js()
    if path is None:
        raise ApiProblem(404, "not-found", "the plotly package is not installed")
    return FileResponse(path, media_type="text/javascript", headers={"Cache-Control": "max-age=86400"})


@router.get("/static/web/{name}")
async def web_asset(name: str) -> FileResponse:
    path = _STATIC / name
    if name not in {"view.js"} or not path.is_file():
        raise ApiProblem(404, "not-found", f"no asset {name!r}")
    return FileResponse(path, media_type="text/javascript")


def _page(kind: str, item_id: str, title: str) -> HTMLResponse:
    safe = {
        k: v.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
        for k, v in {"kind": kind, "id": item_id, "title": title}.items()
    }
    return HTMLResponse(_PAGE.substitute(safe))


@router.get("/view/plans/{plan_id}")
async def view_plan(plan_id: str) -> HTMLResponse:
    return _page("plans", plan_id, f"msf-gcs plan {plan_id}")


@router.get("/view/flights/{flight_id}")
async def view_flight(flight_id: str) -> HTMLResponse:
    return _page("flights", flight_id, f"msf-gcs flight {flight_id}")


async def _plan_doc(services: Services, plan_id: str) -> dict[str, Any]:
    row = await asyncio.to_thread(services.store.get_plan, plan_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no plan {plan_id!r}")
    document: dict[str, Any] = json.loads(row["body"])
    return document


@router.get("/view/plans/{plan_id}/figure.json")
async def plan_figure_json(plan_id: str, services: ServicesDep, _: Read) -> JSONResponse:
    doc = await _plan_doc(services, plan_id)
    scenario = load_scenario(doc["scenario"])
    figure = plan_figure(scenario, doc, title=f"{scenario.name}: {doc['planner']} ({doc['status']})")
    length = doc["metrics"].get("length_m")
    figure["caption"] = f"plan {plan_id}: {doc['status']}" + (f", {length:.2f} m" if length else "")
    return JSONResponse(figure)


def _movers(value: Any) -> dict[str, Any]:
    """A track point's ``movers`` (stored as JSON text, or already a dict in the live track)."""
    if isinstance(value, str):
        parsed: dict[str, Any] = json.loads(value)
        return parsed
    return value or {}


@router.get("/view/flights/{flight_id}/figure.json")
async def flight_figure_json(flight_id: str, services: ServicesDep, _: Read) -> JSONResponse:
    row = await asyncio.to_thread(services.store.get_flight, flight_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no flight {flight_id!r}")
    doc = await _plan_doc(services, row["plan_id"])
    points = await asyncio.to_thread(services.store.get_track, flight_id)
    live = services.flights.flights.get(flight_id)
    state = row["state"] if live is None else live.state
    if live is not None and not points:
        points = list(live.track)
    track = [(p["x_m"], p["y_m"], p["z_m"]) for p in points]
    movers = [_movers(p.get("movers")) for p in points]
    if live is not None and state not in ENDED:
        movers.append(live.movers())  # where they are now
    scenario = load_scenario(doc["scenario"])
    figure = flight_figure(scenario, doc, track, movers, title=f"{scenario.name}: flight {flight_id} ({state})")
    figure["live"] = live is not None and state not in ENDED
    figure["caption"] = f"flight {flight_id}: {state}, {len(track)} track points"
    return JSONResponse(figure)
