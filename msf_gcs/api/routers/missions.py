"""``/v1/missions/{id}``: an upload's progress (items sent, resends) and outcome."""

from __future__ import annotations

import asyncio
import json

from fastapi import APIRouter

from msf_gcs.api.deps import Read, ServicesDep
from msf_gcs.api.problems import ApiProblem, problem_responses
from msf_gcs.api.schemas.vehicle import MissionOut

__all__ = ["router"]

router = APIRouter(prefix="/v1/missions", tags=["missions"])


@router.get("/{mission_id}", response_model=MissionOut, operation_id="getMission", responses=problem_responses(404))
async def get_mission(mission_id: str, services: ServicesDep, _: Read) -> MissionOut:
    row = await asyncio.to_thread(services.store.get_mission, mission_id)
    if row is None:
        raise ApiProblem(404, "not-found", f"no mission {mission_id!r}")
    live = services.flights.missions.get(mission_id)
    stats = json.loads(row["stats"])
    if live is not None and row["finished_at"] is None:
        state, progress = live.state, live.progress()
    else:
        state = row["state"]
        total = len(json.loads(row["items"])["items"])
        progress = {"total": total, "sent": int(stats.get("done", 0)), "resends": int(stats.get("resends", 0))}
    return MissionOut(
        id=row["id"],
        vehicle_sysid=row["vehicle_sysid"],
        plan_id=row["plan_id"],
        state=state,
        progress=progress,
        stats=stats,
        problem=None if row["problem"] is None else json.loads(row["problem"]),
        created_at=row["created_at"],
        finished_at=row["finished_at"],
    )
