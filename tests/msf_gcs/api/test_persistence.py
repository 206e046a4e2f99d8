"""Storage on SQLite and on a real PostgreSQL server: everything survives a restart, plans byte for byte, and the
migrations build exactly the tables the code declares."""

from __future__ import annotations

import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext

from msf_gcs.store import Store, migrate, open_engine
from msf_gcs.store.db import current_revision, head_revision
from msf_gcs.store.tables import metadata
from tests.msf_gcs.api.helpers import client, scenario_doc


def test_migrations_match_the_tables(db_url: str) -> None:
    engine = open_engine(db_url)
    try:
        assert migrate(engine) == head_revision()
        with engine.connect() as connection:
            diff = compare_metadata(MigrationContext.configure(connection), metadata)
        assert diff == []
        assert migrate(engine) == current_revision(engine)  # idempotent
    finally:
        engine.dispose()


def test_everything_survives_a_restart(db_url: str) -> None:
    with client(db_url) as api:
        scenario = api.post("/v1/scenarios", json=scenario_doc("paper-map1")).json()
        first = api.post("/v1/plans", json={"scenario_id": scenario["id"], "planner": "astar"})
        assert first.status_code == 201
        events_before = api.get("/v1/events").json()
    with client(db_url) as api:
        again = api.get(first.headers["location"])
        assert again.content == first.content
        assert api.get(f"/v1/scenarios/{scenario['id']}").status_code == 200
        events = api.get("/v1/events").json()["items"]
        kinds = [e["kind"] for e in events]
        assert kinds.count("service.started") == 2
        assert "plan.stored" in kinds
        assert events[: len(events_before["items"])] == events_before["items"]


def test_flight_rows_and_telemetry_round_trip(db_url: str) -> None:
    engine = open_engine(db_url)
    migrate(engine)
    store = Store(engine)
    try:
        row, _ = store.put_scenario(scenario_doc("paper-map1"))
        store.put_plan({"id": "P1", "scenario_id": row["id"], "planner": "astar", "params": "{}", "status": "exact",
                        "body": '{"a": 1}', "length_m": 1.0, "total_ms": 2.0, "created_at": "t"})  # fmt: skip
        store.put_flight({"id": "F1", "vehicle_sysid": 1, "plan_id": "P1", "mission_id": None, "mode": "mission",
                          "state": "created", "summary": "{}", "created_at": "t"})  # fmt: skip
        points = [{"flight_id": "F1", "t_ms": 200 * k, "x_m": k, "y_m": 0.0, "z_m": 1.5, "vx_mps": 1.0, "vy_mps": 0.0,
                   "vz_mps": 0.0, "yaw_deg": 0.0, "mode": "MISSION", "armed": True} for k in range(50)]  # fmt: skip
        store.add_telemetry(points)
        track = store.get_track("F1")
        assert [p["t_ms"] for p in track] == [200 * k for k in range(50)]
        assert track[7]["x_m"] == 7.0 and track[7]["armed"] is True
        store.update_flight("F1", state="landed", ended_at="t2")
        assert store.get_flight("F1")["state"] == "landed"  # type: ignore[index]
        with engine.connect() as connection:
            assert connection.execute(sa.text("SELECT count(*) FROM telemetry")).scalar() == 50
    finally:
        engine.dispose()
