"""``POST /v1/plans`` in real worker processes: 201 + Location, byte-identical reads, failures as 422 problems with
the status as type and the attempt stored, the mission in three formats, and the planning pool's bounds."""

from __future__ import annotations

import asyncio
import json
from concurrent.futures import Executor, Future
from typing import Any

import pytest

from msf_gcs.compute import PlanJob, PlanningPool, PoolBusy, process_executor
from msf_gcs.compute.pool import run_plan_job
from tests.msf_gcs.api.helpers import client, scenario_doc
from vehicle_link import MissionOptions, plan_from_dict, plan_to_mission, to_qgc_plan_text, to_wpl_text

WALLED_GOAL = {
    "format": "msf-scenario/1", "name": "walled-goal", "bounds": {"min": [0, 0, 0], "max": [10, 10, 6]},
    "start": [1, 1, 1], "goal": [7, 7, 3], "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    "obstacles": [{"type": "box", "min": lo, "max": hi} for lo, hi in (
        ([4.5, 4.5, 0], [9.5, 9.5, 0.5]), ([4.5, 4.5, 5.5], [9.5, 9.5, 6]), ([4.5, 4.5, 0], [5, 9.5, 6]),
        ([9, 4.5, 0], [9.5, 9.5, 6]), ([4.5, 4.5, 0], [9.5, 5, 6]), ([4.5, 9, 0], [9.5, 9.5, 6]))],
}  # fmt: skip


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    url = f"sqlite:///{tmp_path_factory.mktemp('plans') / 'plans.db'}"
    with client(url, executor=process_executor, workers=2) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def map1(api) -> str:  # type: ignore[no-untyped-def]
    scenario_id: str = api.post("/v1/scenarios", json=scenario_doc("paper-map1")).json()["id"]
    return scenario_id


def test_plan_is_created_with_location_and_read_back_byte_identical(api, map1: str) -> None:  # type: ignore[no-untyped-def]
    created = api.post("/v1/plans", json={"scenario_id": map1, "params": {"neighbourhood": 26}})
    assert created.status_code == 201
    body = created.json()
    assert created.headers["location"] == f"/v1/plans/{body['id']}"
    assert (body["format"], body["status"], body["scenario_id"]) == ("msf-plan/1", "exact", map1)
    assert body["path_enu_m"][0] == scenario_doc("paper-map1")["start"]
    again = api.get(created.headers["location"])
    assert again.content == created.content
    assert again.headers["etag"] == created.headers["etag"]


def test_inline_scenario_is_stored_and_planned(api) -> None:  # type: ignore[no-untyped-def]
    created = api.post("/v1/plans", json={"scenario": scenario_doc("paper-map2"), "planner": "astar-greedy"})
    assert created.status_code == 201
    scenario = api.get(f"/v1/scenarios/{created.json()['scenario_id']}")
    assert scenario.json()["name"] == "paper-map2"


def test_no_path_is_422_with_the_status_as_type_and_the_attempt_stored(api) -> None:  # type: ignore[no-untyped-def]
    failed = api.post("/v1/plans", json={"scenario": WALLED_GOAL})
    assert (failed.status_code, failed.headers["content-type"]) == (422, "application/problem+json")
    problem = failed.json()
    assert (problem["type"], problem["plan_status"]) == ("/problems/no-path", "no_path")
    stored = api.get(problem["plan_href"])
    assert stored.status_code == 200 and stored.json()["status"] == "no_path"
    assert api.get(f"{problem['plan_href']}/mission").status_code == 409


def test_infeasible_plan_is_422_too(api) -> None:  # type: ignore[no-untyped-def]
    doc = scenario_doc("paper-map1")
    doc["vehicle"]["max_turn_deg"] = 5.0
    failed = api.post("/v1/plans", json={"scenario": doc, "planner": "astar"})
    assert failed.status_code == 422
    problem = failed.json()
    assert problem["type"] == "/problems/infeasible"
    assert any("max_turn_deg" in v for v in problem["violations"])


def test_bad_requests_name_their_field(api, map1: str) -> None:  # type: ignore[no-untyped-def]
    cases: list[tuple[dict[str, Any], str]] = [
        ({"scenario_id": "nope"}, "/scenario_id"),
        ({}, ""),
        ({"scenario_id": map1, "planner": "dijkstra"}, "/planner"),
        ({"scenario_id": map1, "params": {"neighbourhood": 27}}, "/params/neighbourhood"),
        ({"scenario_id": map1, "params": {"lam": 2}}, "/params/lam"),
        ({"scenario": {**scenario_doc("paper-map1"), "resolution_m": -1}}, "/scenario/resolution_m"),
    ]
    for body, pointer in cases:
        response = api.post("/v1/plans", json=body)
        assert response.status_code == 422, body
        assert response.json()["errors"][0]["pointer"] == pointer, response.json()


def test_mission_formats_are_the_link_exports(api, map1: str) -> None:  # type: ignore[no-untyped-def]
    created = api.post("/v1/plans", json={"scenario_id": map1})
    location = created.headers["location"]
    plan = plan_from_dict(created.json())
    items = plan_to_mission(plan, MissionOptions())
    assert api.get(f"{location}/mission", params={"format": "wpl"}).text == to_wpl_text(items)
    assert api.get(f"{location}/mission", params={"format": "qgc-plan"}).text == to_qgc_plan_text(plan, items)
    listed = api.get(f"{location}/mission").json()
    assert listed["format"] == "msf-mission/1"
    assert [i["seq"] for i in listed["items"]] == list(range(len(items)))
    assert api.get(f"{location}/mission", params={"format": "kml"}).status_code == 422


class _Stuck(Executor):
    """Never finishes a plan (other tasks, the warm-up, run at once): the pool's bound and deadline must answer."""

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        if fn is not run_plan_job:
            future.set_result(fn(*args, **kwargs))
        return future


def test_pool_rejects_beyond_its_bound() -> None:
    async def scenario() -> None:
        pool = PlanningPool(_Stuck(), workers=1, queue_bound=2, timeout_s=30)
        job = PlanJob(scenario_sha256="x", scenario_json="{}", planner="msf-mtpo")
        waiting = [asyncio.create_task(pool.plan(job)) for _ in range(3)]
        await asyncio.sleep(0)
        with pytest.raises(PoolBusy):
            await pool.plan(job)
        assert (pool.in_flight, pool.rejected) == (3, 1)
        for task in waiting:
            task.cancel()
        await asyncio.gather(*waiting, return_exceptions=True)
        assert pool.in_flight == 0

    asyncio.run(scenario())


def test_queue_full_is_503_with_retry_after(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with client(f"sqlite:///{tmp_path / 'q.db'}", executor=lambda n: _Stuck(), workers=1, queue_bound=0,
                plan_timeout_s=0.5) as api:  # fmt: skip
        scenario_id = api.post("/v1/scenarios", json=scenario_doc("paper-map1")).json()["id"]
        late = api.post("/v1/plans", json={"scenario_id": scenario_id})
        assert (late.status_code, late.json()["type"]) == (503, "/problems/planning-timeout")
        assert late.headers["retry-after"] == "1"
    assert json.loads(late.text)["retry_after_s"] == 1


def test_workers_that_lost_a_scenario_ask_for_its_text() -> None:
    from concurrent.futures import ThreadPoolExecutor

    from msf_gcs.compute import pool as pool_module
    from msf_gcs.store import canonical_json, sha256_text

    text = canonical_json(scenario_doc("paper-map1"))
    job = PlanJob(scenario_sha256=sha256_text(text), scenario_json=text, planner="astar")

    async def scenario() -> list[str]:
        pool = PlanningPool(ThreadPoolExecutor(1), workers=1, queue_bound=4)
        statuses = [(await pool.plan(job)).status for _ in range(3)]  # from the 3rd on the text is left out
        pool_module._scenarios.clear()  # as a recycled worker would be
        statuses.append((await pool.plan(job)).status)
        pool.shutdown()
        return statuses

    assert asyncio.run(scenario()) == ["exact"] * 4
    with pytest.raises(pool_module.NeedScenario):
        run_plan_job(PlanJob(scenario_sha256="unknown", scenario_json=None, planner="astar"))


def test_a_plan_over_the_service_budget_is_422_budget_exhausted(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``plan_budget_s`` ends a long plan in the worker as ``budget_exhausted`` instead of leaving it running."""
    from msf_gcs import worlds

    with client(f"sqlite:///{tmp_path / 'b.db'}", plan_budget_s=1e-6) as api:
        late = api.post("/v1/plans", json={"scenario": worlds.enclosed_goal(), "planner": "astar"})
        assert late.status_code == 422, late.text
        problem = late.json()
        assert (problem["type"], problem["plan_status"]) == ("/problems/budget-exhausted", "budget_exhausted")
