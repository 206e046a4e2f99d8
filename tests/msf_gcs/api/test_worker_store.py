"""Planning workers store the plans they make (``PlanningPool.store_url``): before they answer, in their own
connection; a late job or a failed write is left to the service."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import pytest
import sqlalchemy as sa

from msf_gcs.compute import PlanJob, process_executor
from msf_gcs.compute.pool import run_plan_job, shared_store_url
from msf_gcs.store import Store, migrate, open_engine
from msf_gcs.store.ids import new_id
from tests.msf_gcs.api.helpers import client, scenario_doc
from tests.msf_gcs.api.test_plans import WALLED_GOAL


def _store(path: Path) -> tuple[Store, dict[str, str]]:
    engine = open_engine(f"sqlite:///{path}")
    migrate(engine)
    store = Store(engine)
    row, _ = store.put_scenario(scenario_doc("paper-map1"))
    return store, row


def _job(row: dict[str, str], **extra: object) -> PlanJob:
    return PlanJob(
        scenario_sha256=row["sha256"],
        scenario_json=row["body"],
        planner="msf-mtpo",
        plan_id=new_id(),
        scenario_id=row["id"],
        **extra,  # type: ignore[arg-type]
    )


def test_a_worker_stores_the_plan_and_its_event_before_it_answers(tmp_path: Path) -> None:
    store, row = _store(tmp_path / "w.db")
    url = shared_store_url(store.engine)
    assert url is not None
    job = _job(row, store_url=url, store_by=time.monotonic() + 60)
    outcome = run_plan_job(job)
    assert outcome.status == "exact" and outcome.stored is not None
    text, event = outcome.stored
    found = store.get_plan(job.plan_id)
    assert found is not None and found["body"] == text and found["status"] == "exact"
    assert text.startswith(f'{{"id":"{job.plan_id}","scenario_id":"{row["id"]}",')
    (stored_event,) = [e for e in store.events_after(0, limit=100) if e.kind == "plan.stored"]
    assert stored_event.id == event.id and event.payload["plan_id"] == job.plan_id


def test_a_late_job_or_a_failed_write_is_left_to_the_service(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    store, row = _store(tmp_path / "w.db")
    url = shared_store_url(store.engine)
    late = _job(row, store_url=url, store_by=time.monotonic() - 1)
    assert run_plan_job(late).stored is None
    assert store.get_plan(late.plan_id) is None
    empty = tmp_path / "empty.db"  # no tables: the write fails, the plan comes back unstored
    sa.create_engine(f"sqlite:///{empty}").dispose()
    with caplog.at_level(logging.WARNING, logger="msf_gcs.compute.pool"):
        outcome = run_plan_job(_job(row, store_url=f"sqlite:///{empty}"))
    assert outcome.status == "exact" and outcome.stored is None
    assert "could not store plan" in caplog.text


def test_only_a_database_other_processes_can_open_is_shared(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for memory in ("sqlite://", "sqlite:///:memory:"):
        assert shared_store_url(sa.create_engine(memory)) is None
    assert shared_store_url(sa.create_engine("sqlite:///rel.db")) == f"sqlite:///{tmp_path / 'rel.db'}"
    server = "postgresql+psycopg://user:secret@127.0.0.1:5432/msf"
    assert shared_store_url(sa.create_engine(server)) == server


def test_the_service_answers_what_its_worker_stored(db_url: str) -> None:
    """On SQLite and PostgreSQL: the 201's text is the stored plan (GET byte-identical, ETag equal), its event is
    listed, and a failed attempt (422) is stored by the worker too."""
    with client(db_url, executor=process_executor, workers=1) as api:
        assert api.app.state.services.pool.store_url is not None  # type: ignore[attr-defined]
        scenario_id = api.post("/v1/scenarios", json=scenario_doc("paper-map1")).json()["id"]
        created = api.post("/v1/plans", json={"scenario_id": scenario_id})
        assert created.status_code == 201
        again = api.get(created.headers["location"])
        assert again.content == created.content and again.headers["etag"] == created.headers["etag"]
        plan_id = created.json()["id"]
        kinds = [(e["kind"], e["payload"].get("plan_id")) for e in api.get("/v1/events").json()["items"]]
        assert ("plan.stored", plan_id) in kinds
        failed = api.post("/v1/plans", json={"scenario": WALLED_GOAL})
        assert (failed.status_code, failed.json()["plan_status"]) == (422, "no_path")
        stored = api.get(failed.json()["plan_href"])
        assert stored.status_code == 200 and stored.json()["status"] == "no_path"


def test_workers_store_only_a_plan_alone_in_flight(tmp_path: Path) -> None:
    """Two processes writing one SQLite file wait in its sleeping busy handler: with more than one plan in flight
    the service stores them (the pool leaves ``store_url`` out of the job)."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from msf_gcs.compute import PlanningPool

    store, row = _store(tmp_path / "w.db")

    async def scenario() -> tuple[bool, list[bool]]:
        pool = PlanningPool(ThreadPoolExecutor(2), workers=2, queue_bound=4)
        pool.store_url = shared_store_url(store.engine)  # as for a WorkerPool (a thread pool plans in-process here)
        alone = (await pool.plan(_job(row))).stored is not None
        together = await asyncio.gather(*(pool.plan(_job(row)) for _ in range(2)))
        pool.shutdown()
        return alone, [outcome.stored is not None for outcome in together]

    alone, together = asyncio.run(scenario())
    assert alone
    assert together == [True, False]  # the first was alone when it was sent, the second was not
