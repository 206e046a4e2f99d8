"""The MAVLink gateway inside the service (``msf-gcs serve --gcs URL``): built from the settings, and the missions
GCSs upload through it recorded like the service's own (a ``missions`` row, ``mission.*`` events, the vehicle busy
while its upload runs)."""

from __future__ import annotations

import asyncio
import json
import logging
from concurrent.futures import Executor
from typing import Any

from msf_gcs.gateway import BrokeredMission, BrokerOptions, Gateway, GatewaySettings
from msf_gcs.mission_json import mission_document
from msf_gcs.settings import Settings
from msf_gcs.store.ids import new_id, utc_now

__all__ = ["BrokeredMissions", "build_gateway"]

_log = logging.getLogger(__name__)

_STATES = {"planning": "queued", "uploading": "uploading", "accepted": "succeeded"}


def build_gateway(settings: Settings, executor: Executor, recorder: BrokeredMissions) -> Gateway:
    """The gateway between ``settings.vehicles[0]`` and ``settings.gcs`` (checked by ``msf-gcs serve``)."""
    from planners import load_scenario

    scenario = load_scenario(settings.scenario) if settings.scenario else None
    if scenario is None and settings.gcs_mission == "plan":
        raise ValueError("--gcs: planning GCS missions needs --scenario")
    gateway_settings = GatewaySettings(
        vehicle_url=settings.vehicles[0],
        gcs_urls=settings.gcs,
        scenario=scenario,
        mission=settings.gcs_mission,
        broker=BrokerOptions(ack=settings.gcs_ack, readback=settings.gcs_readback, fence=settings.gcs_fence),
    )
    return Gateway(gateway_settings, executor, on_mission=recorder)


class BrokeredMissions:
    """``on_mission`` of the gateway: keeps one ``missions`` row per brokered upload and publishes its events."""

    def __init__(self) -> None:
        self.services: Any = None  # msf_gcs.api.services.Services, set by the lifespan
        self._rows: dict[int, str] = {}
        self._tasks: set[asyncio.Task[None]] = set()
        self._lock: asyncio.Lock | None = None

    def __call__(self, record: BrokeredMission) -> None:
        snapshot = {
            "id": record.id, "source": record.source, "state": record.state, "result": record.result,
            "text": record.text, "length_m": record.length_m, "sparse": list(record.sparse_items),
            "dense": list(record.dense_items), "finished": record.finished_s is not None,
        }  # fmt: skip
        task = asyncio.get_running_loop().create_task(self._save(snapshot))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _save(self, record: dict[str, Any]) -> None:
        self._lock = self._lock or asyncio.Lock()
        async with self._lock:  # one record's states in order
            await self._write(record)

    async def _write(self, record: dict[str, Any]) -> None:
        services = self.services
        if services is None or not services.vehicles.vehicles:
            return
        vehicle = services.vehicles.vehicles[0]
        state = _STATES.get(record["state"], "failed")
        stats = {
            "source": record["source"], "stage": record["state"], "length_m": record["length_m"],
            "sparse": mission_document(record["sparse"]), "done": len(record["dense"]) if state == "succeeded" else 0,
            "text": record["text"],
        }  # fmt: skip
        problem = None
        if state == "failed":
            problem = {"type": "/problems/mission-rejected", "detail": record["text"], "mav_result": record["result"]}
        values: dict[str, Any] = {
            "state": state,
            "items": json.dumps(mission_document(record["dense"]), allow_nan=False),
            "stats": json.dumps(stats, allow_nan=False),
            "problem": None if problem is None else json.dumps(problem),
        }
        try:
            row_id = self._rows.get(record["id"])
            if row_id is None:
                row_id = self._rows[record["id"]] = new_id()
                row = {"id": row_id, "vehicle_sysid": vehicle.sysid or 0, "plan_id": None, "created_at": utc_now()}
                await asyncio.to_thread(services.store.put_mission, {**row, **values})
            else:
                if record["finished"]:
                    values["finished_at"] = utc_now()
                await asyncio.to_thread(services.store.update_mission, row_id, **values)
            vehicle.busy_with = None if record["finished"] else f"{record['source']}:mission:{row_id}"
            kind = "mission.finished" if record["finished"] else "mission.progress"
            payload = {"mission_id": row_id, "state": state, "source": record["source"], "text": record["text"]}
            await services.events.publish(kind, payload, vehicle_sysid=vehicle.sysid)
        except Exception:
            _log.exception("could not record the brokered mission %s", record["id"])

    async def drain(self) -> None:
        while self._tasks:
            await asyncio.gather(*list(self._tasks), return_exceptions=True)
