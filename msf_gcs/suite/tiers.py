"""The seven tiers of the avoidance benchmark (``../shared/design/apf.md`` section (d)) and which episode is which.

The tier of episode ``index`` depends on the index alone, through a fixed pattern of 20 slots holding the
tiers in the note's proportions (T0 x3, T1 x3, T2 x2, T3 x4, T4 x3, T5 x3, T6 x2 per 20: 150/150/100/200/150/150/100
per 1000), spread evenly by slot position. Hence every episode is a pure function of (seed, index), any prefix
of a suite is a smaller suite in nearly the same proportions, the first 7 episodes hold one of each tier, and
every multiple of 20 holds the exact proportions.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PATTERN", "TIERS", "Tier", "tier_counts", "tier_of"]


@dataclass(frozen=True, kw_only=True)
class Tier:
    """One tier: its key (``T0``...), a short name, and its share of 20 episodes."""

    key: str
    name: str
    per_20: int
    description: str


TIERS: tuple[Tier, ...] = (
    Tier(key="T0", name="paper-circles", per_20=3, description="2 circling movers (r 0.5, R 3 m, 0-1 m/s) on map 1"),
    Tier(key="T1", name="crossers", per_20=3, description="4-8 line crossers, 0.5-1.5 m/s, 30-150 deg, open world"),
    Tier(key="T2", name="head-on", per_20=2, description="2-4 head-on or overtaken movers on the path, 0.5-2 m/s"),
    Tier(key="T3", name="dense-mixed", per_20=4, description="10-20 circle/line/erratic movers on maps 4-6"),
    Tier(key="T4", name="fast-erratic", per_20=3, description="6-12 erratic movers 1-3 m/s, noisy late ADS-B"),
    Tier(key="T5", name="erratic-clutter", per_20=3, description="T4 in a pillared corridor or on maps 4-6"),
    Tier(key="T6", name="blocking", per_20=2, description="a hovering blocker or a slow convoy in a door"),
)  # fmt: skip


def _pattern() -> tuple[int, ...]:
    slots = [((k + 0.5) / tier.per_20, t) for t, tier in enumerate(TIERS) for k in range(tier.per_20)]
    return tuple(t for _, t in sorted(slots))


PATTERN = _pattern()


def tier_of(index: int) -> Tier:
    """The tier of episode ``index`` (>= 0)."""
    if index < 0:
        raise ValueError(f"index: must be >= 0, got {index}")
    return TIERS[PATTERN[index % len(PATTERN)]]


def tier_counts(count: int) -> dict[str, int]:
    """How many of the first ``count`` episodes each tier has."""
    counts = {tier.key: 0 for tier in TIERS}
    for index in range(count):
        counts[tier_of(index).key] += 1
    return counts
