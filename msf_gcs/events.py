"""The event log: every event is a row (``events`` table, append-only) and a wake-up for live subscribers
(``GET /v1/events`` as server-sent events, resumable from ``Last-Event-ID`` = the row id)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any

from msf_gcs.store import EventRow, Store

__all__ = ["EventHub"]

_log = logging.getLogger(__name__)


class EventHub:
    def __init__(self, store: Store) -> None:
        self._store = store
        self._changed = asyncio.Event()
        self.last_id = 0
        self._pending: set[asyncio.Task[None]] = set()

    async def publish(
        self, kind: str, payload: dict[str, Any], *, vehicle_sysid: int | None = None, flight_id: str | None = None
    ) -> EventRow:
        row = await asyncio.to_thread(
            self._store.add_event, kind, payload, vehicle_sysid=vehicle_sysid, flight_id=flight_id
        )
        self.announce(row)
        return row

    def announce(self, row: EventRow) -> None:
        """Wake the live subscribers for an event already stored (by a write that stored it with its subject)."""
        self.last_id = max(self.last_id, row.id)
        self._changed.set()
        self._changed = asyncio.Event()

    def publish_soon(self, kind: str, payload: dict[str, Any], **where: Any) -> None:
        """Fire-and-forget :meth:`publish` (for callbacks that cannot await); failures are logged."""

        async def run() -> None:
            try:
                await self.publish(kind, payload, **where)
            except Exception:
                _log.exception("could not store event %s", kind)

        task = asyncio.get_running_loop().create_task(run())
        self._pending.add(task)
        task.add_done_callback(self._pending.discard)

    async def drain(self) -> None:
        """Wait for the fire-and-forget publishes still running (at shutdown)."""
        while self._pending:
            await asyncio.gather(*list(self._pending), return_exceptions=True)

    async def wait(self, timeout_s: float) -> None:
        """Return after the next publish or after ``timeout_s``."""
        changed = self._changed
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(changed.wait(), timeout_s)

    async def after(self, after_id: int, *, limit: int, flight_id: str | None = None) -> list[EventRow]:
        return await asyncio.to_thread(self._store.events_after, after_id, limit=limit, flight_id=flight_id)
