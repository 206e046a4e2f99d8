"""Grid search front end: joins the exact start and goal to the grid and runs A* or bidirectional A*.

Start and goal are arbitrary points. Each is joined by checked segments (capsule and pitch, through the collision
checker) to every free grid node within a small radius, so the returned path begins and ends exactly at them.
The radius grows under a tight pitch limit, since a node one layer up must then be far enough away horizontally.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass
from enum import Enum
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.astar_kernel import astar_kernel
from planners.bidirectional_kernel import bidirectional_kernel
from planners.neighbourhood import NEIGHBOURHOODS, move_set
from planners.search_kernels import link_nodes, octile_slack, pad_clearance, padded_path
from planners.world import CollisionChecker, Points3, World, pitch_ok

__all__ = ["SearchOutcome", "SearchParams", "SearchResult", "grid_search", "return_work_arrays", "work_arrays"]

# The reach a max_pitch_deg of 0.34 deg needs. Below it (down to the 0.1 deg the reader accepts) the candidates stay
# bounded (513 x 513 x 4 nodes), and a start or goal between node layers may find no link where a longer one exists.
_MAX_LINK_REACH_CELLS = 256
MAX_MOVE_CELLS = 16
"""The longest move (cells along any axis) the grid searches use. The searches run on a grid padded by the longest
move (no bounds tests in the kernels), so the long shallow climb moves of a pitch limit below atan(1/16) = 3.6 deg
(up to 2**31 cells) would make the padding, not the world, the size of the search; such moves, and moves longer
than the grid along an axis (they can never join two of its nodes), are left out."""


_KEEP_WORK_BYTES = 256 * 1024**2
"""The work arrays the pool keeps per set at most (a 200 x 200 x 50 lattice's take 123 MB)."""
_KEEP_WORK_SETS = 4
"""Sets the pool keeps at most: one per search running at once (the service's workers, a benchmark's threads)."""
_pool: list[tuple[npt.NDArray[Any], ...]] = []
_pool_lock = threading.Lock()


def _after_fork_in_child() -> None:
    """A process forked while another thread held the pool's lock would wait on it for ever: a fresh lock and an
    empty pool in the child (the process pool of ``msf_gcs.compute`` forks)."""
    global _pool_lock
    _pool_lock = threading.Lock()
    _pool.clear()


os.register_at_fork(after_in_child=_after_fork_in_child)


def _fits_work(arrays: tuple[npt.NDArray[Any], ...], n: int, n_padded: int) -> bool:
    return bool(arrays[0].shape[0] >= n and arrays[3].shape[0] >= n_padded)


def work_arrays(n_padded: int, sides: int) -> tuple[npt.NDArray[Any], ...]:
    """Borrow work arrays of the grid searches for ``n_padded`` padded nodes: labels ``g``, parents, node states
    (``sides`` blocks of ``n_padded + 2``), the padded clearance field and the heap rows of the nodes, of any
    content; then the start's and the goal's link index per padded node, all zero (a borrower sets the entries of
    its links and clears them again before it gives the set back). Give them back with ``return_work_arrays``
    when the search is over.

    The pool keeps sets between searches, in any thread: fresh arrays of a large lattice are fresh pages, each
    zeroed by the kernel on first touch (on the 200 x 200 x 50 map 20k page faults a plan, a quarter of its time),
    and two threads faulting pages in at once wait for each other (measured: two plans in two new threads took
    3.3x as long as one after the other while each thread allocated its own). A set is lent to one search at a
    time, so two searches running at once never share one.
    """
    n = sides * (n_padded + 2)
    with _pool_lock:
        for q, kept in enumerate(_pool):
            if _fits_work(kept, n, n_padded):
                return _pool.pop(q)
        # none fits: the largest is replaced by a set at least as large (popped by position: ``remove`` would
        # compare the arrays)
        largest = _pool.pop(max(range(len(_pool)), key=lambda q: _pool[q][0].shape[0])) if _pool else None
    size = max(n, largest[0].shape[0] if largest is not None else 0)
    padded = max(n_padded, largest[3].shape[0] if largest is not None else 0)
    return (
        np.empty(size),
        np.empty(size, dtype=np.int64),
        np.empty(size, dtype=np.uint8),
        np.empty(padded),
        np.empty(size, dtype=np.int64),
        np.zeros(padded, dtype=np.int32),
        np.zeros(padded, dtype=np.int32),
    )


def return_work_arrays(arrays: tuple[npt.NDArray[Any], ...]) -> None:
    """Give back a set of ``work_arrays`` (kept for the next search when not too large and the pool not full)."""
    if 25 * arrays[0].shape[0] + 16 * arrays[3].shape[0] > _KEEP_WORK_BYTES:
        return
    with _pool_lock:
        if len(_pool) < _KEEP_WORK_SETS:
            _pool.append(arrays)


class SearchOutcome(Enum):
    FOUND = 0
    NO_PATH = 1
    BUDGET_EXHAUSTED = 2


@dataclass(frozen=True, kw_only=True)
class SearchParams:
    """Parameters of the grid search.

    Attributes
    ----------
    neighbourhood
        26 or 98 moves (see ``planners.neighbourhood``).
    bidirectional
        Bidirectional A* with average potentials instead of plain A*.
    max_expansions
        Budget of node expansions before the search gives up with ``BUDGET_EXHAUSTED``.
    """

    neighbourhood: int = 26
    bidirectional: bool = True
    max_expansions: int = 50_000_000

    def __post_init__(self) -> None:
        if self.neighbourhood not in NEIGHBOURHOODS:
            raise ValueError(f"neighbourhood: must be one of {NEIGHBOURHOODS}, got {self.neighbourhood!r}")
        if isinstance(self.max_expansions, bool) or not isinstance(self.max_expansions, int) or self.max_expansions < 1:
            raise ValueError(f"max_expansions: must be an integer >= 1, got {self.max_expansions!r}")


@dataclass(frozen=True, kw_only=True)
class SearchResult:
    """Outcome of one grid search: the path from the exact start to the exact goal, ENU metres."""

    outcome: SearchOutcome
    path_enu_m: Points3
    cost_m: float
    expansions: int


def _move_reach_xy(moves: npt.NDArray[np.int64]) -> float:
    """The longest horizontal move (cells)."""
    return float(np.max(np.hypot(moves[:, 0], moves[:, 1])))


def _link_box(
    checker: CollisionChecker, point: Points3, moves: npt.NDArray[np.int64], move_reach_xy: float | None = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], float]:
    """The index box ``[lo, hi]`` of the grid nodes that may link to ``point``, and the horizontal reach (m).

    In Python floats, not numpy (3-vectors: numpy's call overhead was 22 us per end point); ``move_reach_xy`` is
    ``_move_reach_xy(moves)`` when the caller has it.
    """
    w = checker.world
    res = w.resolution_m
    tan_pitch = w.tan_pitch
    reach_xy = (_move_reach_xy(moves) if move_reach_xy is None else move_reach_xy) * res
    reach_xy = max(2.0 * res, reach_xy + res, (1.5 * res / tan_pitch + res) if tan_pitch > 0 else 0.0)
    reach_xy = min(reach_xy, _MAX_LINK_REACH_CELLS * res)  # a pitch limit near 0 would link the whole layer
    reach_z = 1.5 * res
    origin, shape = w.origin_m, w.shape
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for k, reach in enumerate((reach_xy, reach_xy, reach_z)):
        local = (float(point[k]) - float(origin[k])) / res
        lo[k] = max(math.floor(local - reach / res), 0)
        hi[k] = min(math.ceil(local + reach / res), int(shape[k]) - 1)
    return lo, hi, reach_xy


def _link_candidates(checker: CollisionChecker, point: Points3, moves: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Flat ids of the grid nodes near ``point`` that are free and within the linking radius."""
    w = checker.world
    tan_pitch = w.tan_pitch
    lo, hi, reach_xy = _link_box(checker, point, moves)
    axes = [np.arange(lo[k], hi[k] + 1) for k in range(3)]
    idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    flat = (idx[:, 0] * w.shape[1] + idx[:, 1]) * w.shape[2] + idx[:, 2]
    pos = w.node_position(idx)
    delta = pos - point
    horizontal = np.hypot(delta[:, 0], delta[:, 1])
    keep = (
        (w.clearance_m[flat] >= w.r_safe_m - 1e-9)
        & (horizontal <= reach_xy + 1e-9)
        & (np.abs(delta[:, 2]) <= tan_pitch * horizontal + 1e-9)
    )
    return np.asarray(flat[keep])


def _links(
    checker: CollisionChecker, point: Points3, moves: npt.NDArray[np.int64], move_reach_xy: float | None = None
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Flat ids and lengths of the checked segments joining ``point`` to the grid (one kernel call; the numpy
    version, ``_links_numpy``, cost about 0.4 ms per end point in array set-up)."""
    flat, _, cost = _padded_links(checker, point, moves, move_reach_xy, 0)
    return flat, cost


def _padded_links(
    checker: CollisionChecker, point: Points3, moves: npt.NDArray[np.int64], move_reach_xy: float | None, pad: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """``_links``, with the linked nodes' ids on the grid padded by ``pad`` (``_to_padded``) between them."""
    w = checker.world
    lo, hi, reach_xy = _link_box(checker, point, moves, move_reach_xy)
    p = np.ascontiguousarray(point, dtype=np.float64)
    flat, padded, cost = link_nodes(
        p, lo, hi, reach_xy, w.tan_pitch, w.shape, pad, w.origin_m, w.resolution_m, w.clearance_m, w.r_safe_m,
        *checker.geo(),
    )  # fmt: skip
    return np.asarray(flat), np.asarray(padded), np.asarray(cost)


def _links_numpy(
    checker: CollisionChecker, point: Points3, moves: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """``_links`` in numpy (the reference its kernel is tested against)."""
    flat = _link_candidates(checker, point, moves)
    w = checker.world
    shape = w.shape
    idx = np.stack([flat // (shape[1] * shape[2]), (flat // shape[2]) % shape[1], flat % shape[2]], axis=-1)
    pos = w.node_position(idx)
    free = checker.segments_free(np.repeat(point[None, :], len(flat), axis=0), pos)
    cost = np.linalg.norm(pos - point, axis=1)
    return np.asarray(flat[free], dtype=np.int64), np.asarray(cost[free], dtype=np.float64)


def fitting_moves(
    moves: npt.NDArray[np.int64], shape: npt.NDArray[np.int64] | tuple[int, ...]
) -> npt.NDArray[np.int64]:
    """The moves of at most ``MAX_MOVE_CELLS`` along every axis that fit inside a grid of ``shape``."""
    extent = np.minimum(np.asarray(shape, dtype=np.int64) - 1, MAX_MOVE_CELLS)
    keep = np.all(np.abs(moves) <= extent, axis=1)
    return np.ascontiguousarray(moves[keep])


@dataclass(frozen=True, kw_only=True, eq=False)
class _Lattice:
    """The move set of a search on a grid of one shape, with what the kernels derive from it (memoised: the numpy
    calls cost about 30 us per search; the arrays are shared, never written)."""

    moves: npt.NDArray[np.int64]
    move_len: npt.NDArray[np.float64]
    offsets: npt.NDArray[np.int64]
    pad: int
    pshape: npt.NDArray[np.int64]
    n_padded: int
    unit: bool
    reach_xy: float


@lru_cache(maxsize=64)
def _lattice(neighbourhood: int, max_pitch_deg: float, shape: tuple[int, int, int], res: float) -> _Lattice:
    moves = fitting_moves(move_set(neighbourhood, max_pitch_deg), shape)
    pad = max(int(np.max(np.abs(moves))) if len(moves) else 1, 1)
    pshape = np.asarray(shape, dtype=np.int64) + 2 * pad
    return _Lattice(
        moves=moves,
        move_len=np.linalg.norm(moves, axis=1) * res,
        offsets=(moves[:, 0] * pshape[1] + moves[:, 1]) * pshape[2] + moves[:, 2],
        pad=pad,
        pshape=pshape,
        n_padded=int(np.prod(pshape)),
        unit=bool(np.all(np.abs(moves) <= 1)),
        reach_xy=_move_reach_xy(moves),
    )


def grid_search(
    checker: CollisionChecker, start_enu_m: Points3, goal_enu_m: Points3, params: SearchParams
) -> SearchResult:
    """Shortest grid path (Euclidean costs) from the exact start to the exact goal under the move set."""
    w = checker.world
    start = np.asarray(start_enu_m, dtype=np.float64)
    goal = np.asarray(goal_enu_m, dtype=np.float64)
    shape = (int(w.shape[0]), int(w.shape[1]), int(w.shape[2]))
    lattice = _lattice(params.neighbourhood, float(w.max_pitch_deg), shape, float(w.resolution_m))
    pad = lattice.pad
    start_nodes, start_padded, start_node_cost = _padded_links(checker, start, lattice.moves, lattice.reach_xy, pad)
    goal_nodes, goal_padded, goal_node_cost = _padded_links(checker, goal, lattice.moves, lattice.reach_xy, pad)
    direct_ok = pitch_ok(start, goal, w.tan_pitch) and checker.segment_free(start, goal)
    direct_cost = float(np.linalg.norm(goal - start)) if direct_ok else math.inf
    delta_start = octile_slack(start, start_nodes, w.shape, w.origin_m, w.resolution_m) if lattice.unit else -1.0
    delta_goal = octile_slack(goal, goal_nodes, w.shape, w.origin_m, w.resolution_m) if lattice.unit else -1.0
    g, parent, state, padded, pos, start_index, goal_index = work = work_arrays(
        lattice.n_padded, 2 if params.bidirectional else 1
    )
    try:
        # ids into the link lists, 1-based (0: not joined); the pooled arrays are all zero between searches
        start_index[start_padded] = np.arange(1, len(start_padded) + 1)
        goal_index[goal_padded] = np.arange(1, len(goal_padded) + 1)
        clearance = padded[: lattice.n_padded]
        pad_clearance(w.clearance_m, w.shape, pad, clearance)
        grid = (lattice.pshape, pad, lattice.moves, lattice.offsets, lattice.move_len, w.origin_m, w.resolution_m,
                clearance)  # fmt: skip
        links = (start_index, goal_index, start_padded, start_node_cost, goal_padded, goal_node_cost, direct_cost)
        kernel = bidirectional_kernel if params.bidirectional else astar_kernel
        status, nodes, expansions = kernel(grid, links, checker.geo(), w.r_safe_m, start, goal,
                                           np.int64(params.max_expansions), delta_start, delta_goal, g, parent, state,
                                           pos)  # fmt: skip
    finally:
        start_index[start_padded] = 0
        goal_index[goal_padded] = 0
        return_work_arrays(work)
    outcome = SearchOutcome(int(status))
    if outcome is not SearchOutcome.FOUND:
        return SearchResult(outcome=outcome, path_enu_m=np.empty((0, 3)), cost_m=math.inf, expansions=int(expansions))
    path, cost = padded_path(nodes, lattice.pshape, pad, w.origin_m, w.resolution_m, start, goal)
    return SearchResult(outcome=outcome, path_enu_m=path, cost_m=float(cost), expansions=int(expansions))


def _octile_slack(world: World, point: Points3, nodes: npt.NDArray[np.int64]) -> float:
    """The largest excess of the octile distance over the link length among the links of ``point`` (the numpy
    reference of ``search_kernels.octile_slack``).

    With it, ``octile(v, point) - slack`` is an admissible heuristic over links too (``heuristic``).
    """
    if len(nodes) == 0:
        return 0.0
    shape = world.shape
    idx = np.stack([nodes // (shape[1] * shape[2]), (nodes // shape[2]) % shape[1], nodes % shape[2]], axis=-1)
    d = np.sort(np.abs(world.node_position(idx) - point), axis=1)
    octile = d[:, 2] + (math.sqrt(2.0) - 1.0) * d[:, 1] + (math.sqrt(3.0) - math.sqrt(2.0)) * d[:, 0]
    return float(max(np.max(octile - np.linalg.norm(d, axis=1)), 0.0))


def _to_padded(flat: npt.NDArray[np.int64], shape: npt.NDArray[np.int64], pad: int) -> npt.NDArray[np.int64]:
    """Ids of the padded grid (``search_kernels.pad_clearance``) of the grid nodes ``flat``."""
    py, pz = shape[1] + 2 * pad, shape[2] + 2 * pad
    i, j, k = flat // (shape[1] * shape[2]) + pad, (flat // shape[2]) % shape[1] + pad, flat % shape[2] + pad
    return np.asarray((i * py + j) * pz + k, dtype=np.int64)


def _node_positions(checker: CollisionChecker, nodes: npt.NDArray[np.int64], start: Points3, goal: Points3) -> Points3:
    """The path of flat grid ids ``S, ..., G`` (the unpadded ids of the baselines' kernels)."""
    w = checker.world
    inner = nodes[1:-1]
    idx = np.stack(
        [inner // (w.shape[1] * w.shape[2]), (inner // w.shape[2]) % w.shape[1], inner % w.shape[2]], axis=-1
    )
    return np.vstack([start[None, :], w.node_position(idx).reshape(-1, 3), goal[None, :]])
