"""Move sets of the grid search: the 26-neighbourhood and the paper's extended neighbourhood in 3-D.

The paper's Table 2 (directional constraints of the extended neighbourhood) is lost and its construction is 2-D.
Following NOTES.md (Sec. 2.1), the 3-D extended set is the 26 neighbours plus the primitive offsets of the 5x5x5
block, ``{-2..2}^3`` with gcd 1: 98 moves, the 3-D analogue of the 16-neighbourhood of Rivera, Hernandez and
Baier, "The 2^k neighborhoods for grid path planning", JAIR 67 (2020). "Adaptive" means a move is used at a node
only when its swept capsule is free (the search tests each move lazily through the collision checker), so open
space gets every move and the neighbourhood of an obstacle only the safe subset.

Moves steeper than ``max_pitch_deg`` are removed (a vertical move has 90 deg pitch). When no climbing move
survives (a tight pitch limit), the shortest climbing primitives ``(k*dx, k*dy, +-1)`` that respect the limit are
added for every horizontal direction of the set, so that the search can still change altitude.
"""

from __future__ import annotations

import math
from functools import lru_cache
from itertools import product

import numpy as np
import numpy.typing as npt

__all__ = ["NEIGHBOURHOODS", "move_set"]

NEIGHBOURHOODS = (26, 98)
_MAX_RUN_CELLS = 2**31


def _block(reach: int) -> list[tuple[int, int, int]]:
    moves = []
    for dx, dy, dz in product(range(-reach, reach + 1), repeat=3):
        if (dx, dy, dz) != (0, 0, 0) and math.gcd(abs(dx), abs(dy), abs(dz)) == 1:
            moves.append((dx, dy, dz))
    return moves


def _pitch_deg(d: tuple[int, int, int]) -> float:
    return math.degrees(math.atan2(abs(d[2]), math.hypot(d[0], d[1])))


def _climb_moves(horizontal: list[tuple[int, int, int]], max_pitch_deg: float) -> list[tuple[int, int, int]]:
    tan_pitch = math.tan(math.radians(max_pitch_deg))
    extra = []
    for dx, dy, _ in horizontal:
        run = 1.0 / (tan_pitch * math.hypot(dx, dy)) if tan_pitch > 0.0 else math.inf
        # A run longer than any lattice is never usable; the cap keeps node arithmetic far from int64 overflow.
        k = _MAX_RUN_CELLS if run > _MAX_RUN_CELLS else max(1, math.ceil(run - 1e-12))
        extra.extend([(k * dx, k * dy, 1), (k * dx, k * dy, -1)])
    return extra


def move_set(neighbourhood: int, max_pitch_deg: float) -> npt.NDArray[np.int64]:
    """Integer grid offsets ``(M, 3)`` of the moves allowed under the pitch limit.

    Parameters
    ----------
    neighbourhood
        26 (the unit block) or 98 (the extended 5x5x5 block of primitive offsets).
    max_pitch_deg
        The largest climb or dive angle, degrees in (0, 90].
    """
    if neighbourhood not in NEIGHBOURHOODS:
        raise ValueError(f"neighbourhood: must be one of {NEIGHBOURHOODS}, got {neighbourhood!r}")
    if not 0.0 < max_pitch_deg <= 90.0:
        raise ValueError(f"max_pitch_deg: must be in (0, 90], got {max_pitch_deg!r}")
    return _move_set(neighbourhood, float(max_pitch_deg)).copy()  # a copy: callers may write to it


@lru_cache(maxsize=64)
def _move_set(neighbourhood: int, max_pitch_deg: float) -> npt.NDArray[np.int64]:
    """``move_set`` without the checks, memoised (building it took about 0.2 ms per search)."""
    base = _block(1 if neighbourhood == 26 else 2)
    allowed = [d for d in base if _pitch_deg(d) <= max_pitch_deg + 1e-9]
    if not any(d[2] != 0 for d in allowed):
        horizontal = [d for d in allowed if d[2] == 0]
        allowed.extend(_climb_moves(horizontal, max_pitch_deg))
    return np.array(sorted(allowed), dtype=np.int64)
