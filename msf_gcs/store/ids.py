"""Identifiers and timestamps: ULIDs (time-sortable, 26 Crockford base32 characters) and ISO 8601 UTC text."""

from __future__ import annotations

import datetime as dt
import os
import time

__all__ = ["new_id", "utc_now"]

_ALPHABET = "0123456789ABCDEFGHJKMNPQRSTVWXYZ"


def new_id() -> str:
    """A ULID: 48 bits of milliseconds since the epoch, 80 random bits (https://github.com/ulid/spec)."""
    value = (time.time_ns() // 1_000_000) << 80 | int.from_bytes(os.urandom(10), "big")
    return "".join(_ALPHABET[(value >> shift) & 31] for shift in range(125, -1, -5))


def utc_now() -> str:
    """Now in UTC, ``2026-01-02T03:04:05.678901Z``."""
    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
