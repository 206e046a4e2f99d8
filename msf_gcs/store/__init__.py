"""Persistence of the service: SQLAlchemy 2 Core tables, Alembic migrations, and the repository.

SQLite (WAL) by default, PostgreSQL by URL; see ``db``, ``tables``, ``repo``.
"""

from msf_gcs.store.db import migrate, open_engine
from msf_gcs.store.repo import ApiKeyRow, EventRow, PlanDocument, Store, canonical_json, sha256_text

__all__ = ["ApiKeyRow", "EventRow", "PlanDocument", "Store", "canonical_json", "migrate", "open_engine", "sha256_text"]
