"""The event loop's CPU time for one ``POST /v1/plans`` in the app itself (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.serve_app_cpu [--requests 2000] [--map paper-map4]

The ASGI app called directly (no socket, no HTTP parser) with the planning pool replaced by one that answers a
precomputed, worker-stored outcome at once: what the middleware, the routing, the key check, the validation and the
answer cost per request, in ``time.thread_time()`` of the loop's thread. ``--through-fastapi`` sends the request past
``PlanFastPath`` (the app built without it) to FastAPI's route, the path every request took before.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import tempfile
import time
from collections.abc import MutableMapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from msf_gcs.api import create_app
from msf_gcs.api.routers.plans import PlanFastPath
from msf_gcs.compute import PlanJob, PlanOutcome
from msf_gcs.compute.pool import run_plan_job
from msf_gcs.settings import Settings
from msf_gcs.store import EventRow
from planners import load_scenario, scenario_to_dict

REPO = Path(__file__).resolve().parents[1]


async def _measure(folder: str, name: str, requests: int, through_fastapi: bool) -> float:
    settings = Settings(db_url=f"sqlite:///{folder}/app.db", workers=1, rate_per_s=1e6, rate_burst=10**6)
    app = create_app(settings, executor_factory=lambda n: ThreadPoolExecutor(n))
    if through_fastapi:  # the app as it was before the fast path (the middleware stack is built at the first call)
        app.user_middleware = [m for m in app.user_middleware if m.cls is not PlanFastPath]  # type: ignore[comparison-overlap]
    async with app.router.lifespan_context(app):
        services = app.state.services
        document = scenario_to_dict(load_scenario(json.loads((REPO / "scenarios" / f"{name}.json").read_text())))
        row, _ = services.store.put_scenario(document)
        job = PlanJob(
            scenario_sha256=row["sha256"], scenario_json=row["body"], planner="msf-mtpo", scenario_id=row["id"]
        )
        made = run_plan_job(job)
        event = EventRow(id=1, ts="", kind="plan.stored", vehicle_sysid=None, flight_id=None, payload={})
        outcome = dataclasses.replace(made, stored=('{"id":"P",' + made.document_json[1:], event))

        async def answer(_job: PlanJob) -> PlanOutcome:
            return outcome

        services.pool.plan = answer
        body = json.dumps({"scenario_id": row["id"]}).encode()
        scope: dict[str, Any] = {
            "type": "http",
            "asgi": {"version": "3.0"},
            "http_version": "1.1",
            "method": "POST",
            "scheme": "http",
            "path": "/v1/plans",
            "raw_path": b"/v1/plans",
            "query_string": b"",
            "root_path": "",
            "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json")],
            "client": ("127.0.0.1", 50000),
            "server": ("127.0.0.1", 8000),
        }
        statuses: list[int] = []

        async def receive() -> MutableMapping[str, Any]:
            return {"type": "http.request", "body": body, "more_body": False}

        async def send(message: MutableMapping[str, Any]) -> None:
            if message["type"] == "http.response.start":
                statuses.append(message["status"])

        async def one() -> None:
            await app(dict(scope, state={}), receive, send)

        for _ in range(200):
            await one()
        started = time.thread_time()
        for _ in range(requests):
            await one()
        spent = time.thread_time() - started
        if set(statuses) != {201}:
            raise RuntimeError(f"unexpected answers {sorted(set(statuses))}")
        return spent / requests * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--map", default="paper-map4")
    parser.add_argument("--through-fastapi", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        us = asyncio.run(_measure(folder, args.map, args.requests, args.through_fastapi))
    route = "FastAPI's route (app.router)" if args.through_fastapi else "the whole app (PlanFastPath)"
    print(f"{args.map}: {us:.0f} us of the loop's CPU per POST /v1/plans through {route}")


if __name__ == "__main__":
    main()
