"""Alembic environment: runs on the connection ``msf_gcs.store.db.migrate`` passes (batch mode for SQLite)."""

from __future__ import annotations

import sqlalchemy as sa
from alembic import context

from msf_gcs.store.tables import metadata


def _run(connection: sa.Connection) -> None:
    context.configure(connection=connection, target_metadata=metadata, render_as_batch=True, compare_type=True)
    with context.begin_transaction():
        context.run_migrations()


def main() -> None:
    connection = context.config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    engine = sa.create_engine(context.config.get_main_option("sqlalchemy.url") or "")
    with engine.begin() as fresh:
        _run(fresh)


main()
