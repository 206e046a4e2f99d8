"""The storage schema (SQLAlchemy 2 Core). Documents are stored as JSON **text** (not JSONB) so that a plan read
back after a restart is byte-identical to the one first answered; timestamps are ISO 8601 UTC text."""

from __future__ import annotations

import sqlalchemy as sa

__all__ = ["api_keys", "events", "flights", "metadata", "missions", "plans", "scenarios", "telemetry"]

metadata = sa.MetaData(
    naming_convention={
        "ix": "ix_%(column_0_label)s",
        "uq": "uq_%(table_name)s_%(column_0_name)s",
        "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
        "pk": "pk_%(table_name)s",
    }
)

scenarios = sa.Table(
    "scenarios",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("name", sa.Text, nullable=False),
    sa.Column("sha256", sa.String(64), nullable=False, unique=True),
    sa.Column("body", sa.Text, nullable=False),
    sa.Column("created_at", sa.String(32), nullable=False),
)

plans = sa.Table(
    "plans",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("scenario_id", sa.String(32), sa.ForeignKey("scenarios.id"), nullable=False),
    sa.Column("planner", sa.String(64), nullable=False),
    sa.Column("params", sa.Text, nullable=False),
    sa.Column("status", sa.String(32), nullable=False),
    sa.Column("body", sa.Text, nullable=False),
    sa.Column("length_m", sa.Float, nullable=True),
    sa.Column("total_ms", sa.Float, nullable=False),
    sa.Column("created_at", sa.String(32), nullable=False),
    sa.Index("ix_plans_scenario_created", "scenario_id", "created_at"),
)

missions = sa.Table(
    "missions",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("vehicle_sysid", sa.Integer, nullable=False),
    sa.Column("plan_id", sa.String(32), sa.ForeignKey("plans.id"), nullable=True),
    sa.Column("state", sa.String(32), nullable=False),
    sa.Column("items", sa.Text, nullable=False),
    sa.Column("stats", sa.Text, nullable=False),
    sa.Column("problem", sa.Text, nullable=True),
    sa.Column("created_at", sa.String(32), nullable=False),
    sa.Column("finished_at", sa.String(32), nullable=True),
)

flights = sa.Table(
    "flights",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("vehicle_sysid", sa.Integer, nullable=False),
    sa.Column("plan_id", sa.String(32), sa.ForeignKey("plans.id"), nullable=False),
    sa.Column("mission_id", sa.String(32), sa.ForeignKey("missions.id"), nullable=True),
    sa.Column("mode", sa.String(32), nullable=False),
    sa.Column("state", sa.String(32), nullable=False),
    sa.Column("summary", sa.Text, nullable=False),
    sa.Column("created_at", sa.String(32), nullable=False),
    sa.Column("ended_at", sa.String(32), nullable=True),
)

telemetry = sa.Table(
    "telemetry",
    metadata,
    sa.Column("flight_id", sa.String(32), sa.ForeignKey("flights.id"), primary_key=True),
    sa.Column("t_ms", sa.BigInteger, primary_key=True),
    sa.Column("x_m", sa.Float, nullable=False),
    sa.Column("y_m", sa.Float, nullable=False),
    sa.Column("z_m", sa.Float, nullable=False),
    sa.Column("vx_mps", sa.Float, nullable=False),
    sa.Column("vy_mps", sa.Float, nullable=False),
    sa.Column("vz_mps", sa.Float, nullable=False),
    sa.Column("yaw_deg", sa.Float, nullable=False),
    sa.Column("mode", sa.String(32), nullable=False),
    sa.Column("armed", sa.Boolean, nullable=False),
    sa.Column("movers", sa.Text, nullable=True),  # JSON {callsign: [x, y, z]}: ADS-B tracks, ENU about home
)

events = sa.Table(
    "events",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("ts", sa.String(32), nullable=False),
    sa.Column("kind", sa.String(64), nullable=False),
    sa.Column("vehicle_sysid", sa.Integer, nullable=True),
    sa.Column("flight_id", sa.String(32), nullable=True),
    sa.Column("payload", sa.Text, nullable=False),
    sa.Index("ix_events_flight", "flight_id", "id"),
)

api_keys = sa.Table(
    "api_keys",
    metadata,
    sa.Column("id", sa.String(32), primary_key=True),
    sa.Column("name", sa.Text, nullable=False),
    sa.Column("sha256", sa.String(64), nullable=False, unique=True),
    sa.Column("scopes", sa.Text, nullable=False),
    sa.Column("created_at", sa.String(32), nullable=False),
    sa.Column("revoked_at", sa.String(32), nullable=True),
)
