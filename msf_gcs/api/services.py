"""What the routes share: the settings, the store, the planning pool, the vehicles, the event hub and security.

Built by the lifespan in ``app.py`` (nothing at import time) and reached through ``deps.py``.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

from msf_gcs.api.security import KeyChecker, RateLimiter
from msf_gcs.compute import PlanningPool
from msf_gcs.events import EventHub
from msf_gcs.settings import Settings
from msf_gcs.store import Store
from msf_gcs.vehicles import VehicleManager

__all__ = ["RowCache", "Services"]


class RowCache:
    """A small LRU of immutable rows (scenarios never change once stored; a deleted one is dropped here too)."""

    def __init__(self, size: int = 256) -> None:
        self._rows: OrderedDict[str, dict[str, Any]] = OrderedDict()
        self._size = size

    def get(self, key: str) -> dict[str, Any] | None:
        row = self._rows.get(key)
        if row is not None:
            self._rows.move_to_end(key)
        return row

    def put(self, key: str, row: dict[str, Any]) -> None:
        self._rows[key] = row
        while len(self._rows) > self._size:
            self._rows.popitem(last=False)

    def drop(self, key: str) -> None:
        self._rows.pop(key, None)


@dataclass
class Services:
    settings: Settings
    store: Store
    pool: PlanningPool
    vehicles: VehicleManager
    events: EventHub
    keys: KeyChecker
    limiter: RateLimiter
    flights: Any = None  # msf_gcs.flights.FlightManager, set by the lifespan
    scenario_cache: RowCache = field(default_factory=RowCache)
    extras: dict[str, Any] = field(default_factory=dict)
