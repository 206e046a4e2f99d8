"""The repository: every read and write the service does, as short transactions on one engine.

Called from the thread pool, and ``put_plan_document`` also from a planning worker process on its own engine
(``msf_gcs.compute.pool``); never from the event loop itself. Documents are JSON text; the exact text stored is the
exact text answered.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa

from msf_gcs.store.ids import new_id, utc_now
from msf_gcs.store.tables import api_keys, events, flights, missions, plans, scenarios, telemetry

__all__ = ["ApiKeyRow", "EventRow", "PlanDocument", "Store", "canonical_json", "sha256_text"]


def canonical_json(document: Any) -> str:
    """Compact JSON with sorted keys (the text a scenario's content hash is taken over)."""
    return json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, kw_only=True)
class ApiKeyRow:
    id: str
    name: str
    scopes: frozenset[str]
    created_at: str
    revoked_at: str | None


@dataclass(frozen=True, kw_only=True)
class PlanDocument:
    """A plan to store: its identity, the ``msf-plan/1`` document as compact JSON text (without ``id``), and the
    columns the list view shows."""

    plan_id: str
    scenario_id: str
    planner: str
    params_json: str
    status: str
    length_m: float | None
    total_ms: float
    document_json: str


@dataclass(frozen=True, kw_only=True)
class EventRow:
    id: int
    ts: str
    kind: str
    vehicle_sysid: int | None
    flight_id: str | None
    payload: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "ts": self.ts,
            "kind": self.kind,
            "vehicle_sysid": self.vehicle_sysid,
            "flight_id": self.flight_id,
            "payload": self.payload,
        }


def _event(row: sa.Row[Any]) -> EventRow:
    return EventRow(
        id=row.id,
        ts=row.ts,
        kind=row.kind,
        vehicle_sysid=row.vehicle_sysid,
        flight_id=row.flight_id,
        payload=json.loads(row.payload),
    )


class Store:
    """All persistence of the service over one SQLAlchemy engine."""

    def __init__(self, engine: sa.Engine) -> None:
        self.engine = engine

    def ping(self) -> bool:
        with self.engine.connect() as connection:
            return connection.execute(sa.text("SELECT 1")).scalar() == 1

    # -- scenarios ---------------------------------------------------------------------------------------------

    def put_scenario(self, document: dict[str, Any]) -> tuple[dict[str, Any], bool]:
        """Store a validated scenario document; returns (row, created). The same content hash returns the existing
        row (``created`` False)."""
        body = canonical_json(document)
        digest = sha256_text(body)
        with self.engine.begin() as connection:
            found = connection.execute(sa.select(scenarios).where(scenarios.c.sha256 == digest)).first()
            if found is not None:
                return dict(found._mapping), False
            row = {
                "id": new_id(),
                "name": str(document.get("name", "")),
                "sha256": digest,
                "body": body,
                "created_at": utc_now(),
            }
            try:
                connection.execute(scenarios.insert().values(**row))
            except sa.exc.IntegrityError:
                pass
            else:
                return row, True
        with self.engine.connect() as connection:  # lost a race against an identical insert
            again = connection.execute(sa.select(scenarios).where(scenarios.c.sha256 == digest)).one()
            return dict(again._mapping), False

    def get_scenario(self, scenario_id: str) -> dict[str, Any] | None:
        with self.engine.connect() as connection:
            row = connection.execute(sa.select(scenarios).where(scenarios.c.id == scenario_id)).first()
            return None if row is None else dict(row._mapping)

    def list_scenarios(self, *, limit: int, after: str | None) -> list[dict[str, Any]]:
        query = sa.select(scenarios.c.id, scenarios.c.name, scenarios.c.sha256, scenarios.c.created_at)
        if after is not None:
            query = query.where(scenarios.c.id > after)
        with self.engine.connect() as connection:
            rows = connection.execute(query.order_by(scenarios.c.id).limit(limit))
            return [dict(r._mapping) for r in rows]

    def scenario_in_use(self, scenario_id: str) -> bool:
        with self.engine.connect() as connection:
            used = connection.execute(sa.select(plans.c.id).where(plans.c.scenario_id == scenario_id).limit(1))
            return used.first() is not None

    def delete_scenario(self, scenario_id: str) -> bool:
        with self.engine.begin() as connection:
            return connection.execute(scenarios.delete().where(scenarios.c.id == scenario_id)).rowcount > 0

    # -- plans -------------------------------------------------------------------------------------------------

    def put_plan(self, row: dict[str, Any]) -> None:
        with self.engine.begin() as connection:
            connection.execute(plans.insert().values(**row))

    def put_plan_with_event(self, row: dict[str, Any], kind: str, payload: dict[str, Any]) -> EventRow:
        """Insert a plan row and its event in one transaction (one commit and one thread hop per plan, not two:
        both are stored, or neither); returns the event row."""
        with self.engine.begin() as connection:
            connection.execute(plans.insert(), row)  # parameters, not .values(): the compiled insert is reused
            return self._insert_event(connection, kind, payload)

    def put_plan_document(self, plan: PlanDocument) -> tuple[str, EventRow]:
        """Store a plan made by the planning pool, with its ``plan.stored`` event (one transaction); returns the
        stored text (``id``, ``scenario_id`` and ``created_at`` in front of the document) and the event."""
        created_at = utc_now()
        head = json.dumps(
            {"id": plan.plan_id, "scenario_id": plan.scenario_id, "created_at": created_at}, separators=(",", ":")
        )
        text = head[:-1] + "," + plan.document_json[1:]  # the worker encoded the plan; prepend our three keys
        row = {
            "id": plan.plan_id,
            "scenario_id": plan.scenario_id,
            "planner": plan.planner,
            "params": plan.params_json,
            "status": plan.status,
            "body": text,
            "length_m": plan.length_m,
            "total_ms": plan.total_ms,
            "created_at": created_at,
        }
        payload = {"plan_id": plan.plan_id, "scenario_id": plan.scenario_id, "status": plan.status}
        return text, self.put_plan_with_event(row, "plan.stored", payload)

    def get_plan(self, plan_id: str) -> dict[str, Any] | None:
        with self.engine.connect() as connection:
            row = connection.execute(sa.select(plans).where(plans.c.id == plan_id)).first()
            return None if row is None else dict(row._mapping)

    def list_plans(self, *, limit: int, after: str | None, scenario_id: str | None) -> list[dict[str, Any]]:
        columns = [plans.c[n] for n in ("id", "scenario_id", "planner", "status", "length_m", "total_ms", "created_at")]
        query = sa.select(*columns)
        if after is not None:
            query = query.where(plans.c.id > after)
        if scenario_id is not None:
            query = query.where(plans.c.scenario_id == scenario_id)
        with self.engine.connect() as connection:
            return [dict(r._mapping) for r in connection.execute(query.order_by(plans.c.id).limit(limit))]

    # -- missions and flights ----------------------------------------------------------------------------------

    def put_mission(self, row: dict[str, Any]) -> None:
        with self.engine.begin() as connection:
            connection.execute(missions.insert().values(**row))

    def update_mission(self, mission_id: str, **values: Any) -> None:
        with self.engine.begin() as connection:
            connection.execute(missions.update().where(missions.c.id == mission_id).values(**values))

    def get_mission(self, mission_id: str) -> dict[str, Any] | None:
        with self.engine.connect() as connection:
            row = connection.execute(sa.select(missions).where(missions.c.id == mission_id)).first()
            return None if row is None else dict(row._mapping)

    def put_flight(self, row: dict[str, Any]) -> None:
        with self.engine.begin() as connection:
            connection.execute(flights.insert().values(**row))

    def update_flight(self, flight_id: str, **values: Any) -> None:
        with self.engine.begin() as connection:
            connection.execute(flights.update().where(flights.c.id == flight_id).values(**values))

    def get_flight(self, flight_id: str) -> dict[str, Any] | None:
        with self.engine.connect() as connection:
            row = connection.execute(sa.select(flights).where(flights.c.id == flight_id)).first()
            return None if row is None else dict(row._mapping)

    def list_flights(self, *, limit: int, after: str | None) -> list[dict[str, Any]]:
        query = sa.select(flights)
        if after is not None:
            query = query.where(flights.c.id > after)
        with self.engine.connect() as connection:
            return [dict(r._mapping) for r in connection.execute(query.order_by(flights.c.id).limit(limit))]

    def add_telemetry(self, rows: Sequence[dict[str, Any]]) -> None:
        if rows:
            with self.engine.begin() as connection:
                connection.execute(telemetry.insert(), list(rows))

    def get_track(self, flight_id: str) -> list[dict[str, Any]]:
        query = sa.select(telemetry).where(telemetry.c.flight_id == flight_id).order_by(telemetry.c.t_ms)
        with self.engine.connect() as connection:
            return [dict(r._mapping) for r in connection.execute(query)]

    # -- events ------------------------------------------------------------------------------------------------

    def add_event(
        self, kind: str, payload: dict[str, Any], *, vehicle_sysid: int | None = None, flight_id: str | None = None
    ) -> EventRow:
        with self.engine.begin() as connection:
            return self._insert_event(connection, kind, payload, vehicle_sysid=vehicle_sysid, flight_id=flight_id)

    @staticmethod
    def _insert_event(
        connection: sa.Connection,
        kind: str,
        payload: dict[str, Any],
        *,
        vehicle_sysid: int | None = None,
        flight_id: str | None = None,
    ) -> EventRow:
        ts = utc_now()
        values: dict[str, Any] = {
            "ts": ts,
            "kind": kind,
            "vehicle_sysid": vehicle_sysid,
            "flight_id": flight_id,
            "payload": json.dumps(payload, separators=(",", ":"), allow_nan=False),
        }
        new = connection.execute(events.insert().returning(events.c.id), values).scalar_one()
        return EventRow(
            id=int(new), ts=ts, kind=kind, vehicle_sysid=vehicle_sysid, flight_id=flight_id, payload=payload
        )

    def events_after(self, after_id: int, *, limit: int, flight_id: str | None = None) -> list[EventRow]:
        query = sa.select(events).where(events.c.id > after_id)
        if flight_id is not None:
            query = query.where(events.c.flight_id == flight_id)
        with self.engine.connect() as connection:
            return [_event(r) for r in connection.execute(query.order_by(events.c.id).limit(limit))]

    # -- API keys ----------------------------------------------------------------------------------------------

    def add_api_key(self, name: str, digest: str, scopes: Iterable[str]) -> ApiKeyRow:
        row = ApiKeyRow(id=new_id(), name=name, scopes=frozenset(scopes), created_at=utc_now(), revoked_at=None)
        with self.engine.begin() as connection:
            connection.execute(
                api_keys.insert().values(
                    id=row.id, name=name, sha256=digest, scopes=",".join(sorted(row.scopes)), created_at=row.created_at
                )
            )
        return row

    def api_key_by_digest(self, digest: str) -> ApiKeyRow | None:
        with self.engine.connect() as connection:
            row = connection.execute(sa.select(api_keys).where(api_keys.c.sha256 == digest)).first()
        if row is None:
            return None
        scopes = frozenset(s for s in row.scopes.split(",") if s)
        return ApiKeyRow(id=row.id, name=row.name, scopes=scopes, created_at=row.created_at, revoked_at=row.revoked_at)

    def active_key_count(self) -> int:
        query = sa.select(sa.func.count()).select_from(api_keys).where(api_keys.c.revoked_at.is_(None))
        with self.engine.connect() as connection:
            return int(connection.execute(query).scalar_one())

    def revoke_api_key(self, key_id: str) -> bool:
        with self.engine.begin() as connection:
            done = connection.execute(
                api_keys.update()
                .where(api_keys.c.id == key_id, api_keys.c.revoked_at.is_(None))
                .values(revoked_at=utc_now())
            )
            return done.rowcount > 0

    def list_api_keys(self) -> list[ApiKeyRow]:
        with self.engine.connect() as connection:
            rows = connection.execute(sa.select(api_keys).order_by(api_keys.c.id)).all()
        return [
            ApiKeyRow(
                id=r.id,
                name=r.name,
                scopes=frozenset(s for s in r.scopes.split(",") if s),
                created_at=r.created_at,
                revoked_at=r.revoked_at,
            )
            for r in rows
        ]
