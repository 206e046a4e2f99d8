"""The control clock: the vehicle's own time (``time_boot_ms``) estimated at any local time (sans-I/O).

A ground loop that ticks on its own wall clock flies a simulator at ``--speedup 10`` ten times too slowly; one that
ticks on the vehicle's clock flies it exactly as at speedup 1. Every vehicle message that carries ``time_boot_ms``
(LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT, ...) is a sample ``(boot_s, local_s)``. The rate of vehicle
time per local second is the slope over a long baseline (re-anchored every ``anchor_s`` local seconds); the offset
is the latest sample's, never moved backwards (a late, delayed sample does not pull the clock back), so ``now`` is
monotonic. Before the first sample, or after the vehicle's clock jumps back (a reboot), the clock restarts.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["ControlClock"]

_WRAP_MS = 1 << 32


class ControlClock:
    """Vehicle time in seconds since its boot, estimated from its messages; ``now(local_s)``."""

    def __init__(self, *, anchor_s: float = 5.0, max_rate: float = 1000.0, min_baseline_s: float = 0.2) -> None:
        if not (math.isfinite(anchor_s) and anchor_s > 0.0):
            raise ValueError(f"anchor_s: must be > 0, got {anchor_s!r}")
        self.anchor_s = anchor_s
        self.max_rate = max_rate
        self.min_baseline_s = min_baseline_s
        self._anchor: tuple[float, float] | None = None  # (boot_s, local_s)
        self._next_anchor: tuple[float, float] | None = None
        self._last: tuple[float, float] | None = None
        self._latest_now = -math.inf
        self.rate = 1.0
        self.samples = 0

    @property
    def synced(self) -> bool:
        """True once the vehicle's time has been seen."""
        return self._last is not None

    @property
    def last_boot_s(self) -> float:
        """The newest vehicle time received (``nan`` before any)."""
        return self._last[0] if self._last is not None else math.nan

    def on_message(self, msg: Any, local_s: float) -> list[Any]:
        """Take ``time_boot_ms`` from a vehicle message that has it (the caller filters the sender)."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if isinstance(boot_ms, int):
            self.observe(boot_ms / 1000.0, local_s)
        return []

    def observe(self, boot_s: float, local_s: float) -> None:
        """One sample: the vehicle said ``boot_s`` and it arrived at ``local_s``."""
        if self._last is not None and boot_s < self._last[0] - 1.0 and boot_s + _WRAP_MS / 1000.0 - self._last[0] > 1.0:
            self._anchor = self._next_anchor = self._last = None  # the vehicle restarted
            self._latest_now, self.rate = -math.inf, 1.0
        self.samples += 1
        if self._anchor is None:
            self._anchor = self._next_anchor = (boot_s, local_s)
        elif self._next_anchor is not None and local_s - self._next_anchor[1] >= self.anchor_s:
            self._anchor, self._next_anchor = self._next_anchor, (boot_s, local_s)
        if self._last is None or boot_s >= self._last[0]:
            self._last = (boot_s, local_s)
        span_local = self._last[1] - self._anchor[1]
        if span_local >= self.min_baseline_s:
            rate = (self._last[0] - self._anchor[0]) / span_local
            self.rate = min(max(rate, 1.0 / self.max_rate), self.max_rate)

    def now(self, local_s: float) -> float:
        """Vehicle time now (s); before any sample, ``local_s`` itself."""
        if self._last is None:
            return local_s
        boot_s, at_s = self._last
        estimate = max(boot_s + (local_s - at_s) * self.rate, self._latest_now)
        self._latest_now = estimate
        return estimate

    def local_at(self, vehicle_s: float, local_s: float) -> float:
        """The local time at which the vehicle's clock will read ``vehicle_s`` (for sleeping until a tick)."""
        ahead = vehicle_s - self.now(local_s)
        return local_s + max(ahead, 0.0) / self.rate
