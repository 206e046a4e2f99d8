"""API keys, scopes and the per-key rate limit.

A key is ``msf_`` + 43 URL-safe characters, shown once by ``msf-gcs keys create``; the database keeps its SHA-256
only (compared in constant time by lookup of the digest). Scopes: ``read`` (GET), ``plan`` (scenarios, plans),
``fly`` (vehicle commands, missions, flights), ``admin`` (all of them). While the database holds no active key the
service is open (``serve`` allows that on a loopback address only); as soon as one exists every ``/v1`` route needs
a key with its scope: missing or unknown key 401, wrong scope 403, over the rate 429 + Retry-After.
"""

from __future__ import annotations

import asyncio
import hashlib
import math
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from msf_gcs.store import ApiKeyRow, Store

__all__ = ["SCOPES", "KeyChecker", "Principal", "RateLimiter", "generate_key", "hash_key", "parse_scopes"]

SCOPES = ("read", "plan", "fly", "admin")
_PREFIX = "msf_"


def generate_key() -> str:
    return _PREFIX + secrets.token_urlsafe(32)


def hash_key(key: str) -> str:
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def parse_scopes(text: str) -> frozenset[str]:
    """``read,plan`` -> scopes; raises ``ValueError`` naming an unknown scope."""
    scopes = frozenset(s.strip() for s in text.split(",") if s.strip())
    unknown = sorted(scopes - set(SCOPES))
    if unknown or not scopes:
        raise ValueError(f"--scopes: unknown scope {unknown[0]!r}" if unknown else "--scopes: give at least one scope")
    return scopes


@dataclass(frozen=True, kw_only=True)
class Principal:
    """Who is calling: a key (``key_id``) or nobody in open mode (``key_id`` None, every scope)."""

    key_id: str | None
    name: str
    scopes: frozenset[str]

    def allows(self, scope: str) -> bool:
        return "admin" in self.scopes or scope in self.scopes


OPEN = Principal(key_id=None, name="open", scopes=frozenset(SCOPES))


class AuthFailure(Exception):  # noqa: N818 - answered 401/403
    def __init__(self, status: int, detail: str) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail


class KeyChecker:
    """Resolves ``X-API-Key`` values against the store, with a short cache (keys made by the CLI show up within
    ``ttl_s``)."""

    def __init__(self, store: Store, *, ttl_s: float = 2.0, clock: Callable[[], float] = time.monotonic) -> None:
        self._store = store
        self._ttl_s = ttl_s
        self._clock = clock
        self._keys: dict[str, tuple[float, ApiKeyRow | None]] = {}
        self._count: tuple[float, int] = (-math.inf, 0)

    async def keys_configured(self) -> bool:
        checked, count = self._count
        if self._clock() - checked > self._ttl_s:
            count = await asyncio.to_thread(self._store.active_key_count)
            self._count = (self._clock(), count)
        return count > 0

    async def authenticate(self, key: str | None, scope: str) -> Principal:
        if not await self.keys_configured():
            return OPEN
        if not key:
            raise AuthFailure(401, "this route needs an API key in the X-API-Key header")
        digest = hash_key(key)
        cached = self._keys.get(digest)
        if cached is None or self._clock() - cached[0] > self._ttl_s:
            row = await asyncio.to_thread(self._store.api_key_by_digest, digest)
            cached = (self._clock(), row)
            if len(self._keys) > 10_000:
                self._keys.clear()
            self._keys[digest] = cached
        row = cached[1]
        if row is None or row.revoked_at is not None:
            raise AuthFailure(401, "unknown or revoked API key")
        principal = Principal(key_id=row.id, name=row.name, scopes=row.scopes)
        if not principal.allows(scope):
            raise AuthFailure(
                403, f"the key {row.name!r} lacks the scope {scope!r} (has {','.join(sorted(row.scopes))})"
            )
        return principal


@dataclass
class _Bucket:
    tokens: float
    updated_s: float


@dataclass
class RateLimiter:
    """A token bucket per caller: ``rate_per_s`` refill, ``burst`` capacity."""

    rate_per_s: float
    burst: int
    clock: Callable[[], float] = time.monotonic
    _buckets: dict[str, _Bucket] = field(default_factory=dict)

    def take(self, caller: str) -> float:
        """0 when the request may go on, else the seconds until a token is back."""
        now = self.clock()
        bucket = self._buckets.get(caller)
        if bucket is None:
            if len(self._buckets) > 100_000:
                self._buckets.clear()
            bucket = self._buckets[caller] = _Bucket(tokens=float(self.burst), updated_s=now)
        bucket.tokens = min(float(self.burst), bucket.tokens + (now - bucket.updated_s) * self.rate_per_s)
        bucket.updated_s = now
        if bucket.tokens >= 1.0:
            bucket.tokens -= 1.0
            return 0.0
        return (1.0 - bucket.tokens) / self.rate_per_s
