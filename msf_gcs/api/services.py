"""What the routes share: the settings, the store, the planning pool, the vehicles, the event hub and security.

Built by the lifespan in ``app.py`` (nothing at import time) and reached through ``deps.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from msf_gcs.api.security import KeyChecker, RateLimiter
from msf_gcs.compute import PlanningPool
from msf_gcs.events import EventHub
from msf_gcs.settings import Settings
from msf_gcs.store import Store
from msf_gcs.vehicles import VehicleManager

__all__ = ["Services"]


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
    extras: dict[str, Any] = field(default_factory=dict)
