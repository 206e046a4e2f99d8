"""The limit-aware planning stage: a grid search and a pruning that respect the turn limit as well as the pitch
limit and the clearance.

The ordinary pipeline searches nodes only, so its path may reverse on the spot (a climb under a tight pitch
limit zig-zags across the map with 127 deg turns at the ends) and smoothing cannot always round such a corner
within the pitch limit. Here the search runs over (node, incoming move) states and only allows a move whose
direction turns by at most ``max_turn_deg`` from the incoming one (``turn_kernels.turn_search_kernel``): a
reversal becomes a turnaround of two or more corners, a climb in a shaft a helix. The result is the shortest
path of that state graph, so wherever the lattice holds a path within the limits, it is found. Pruning then
keeps the turn limit at every new corner (``turn_kernels.turn_dp_kernel``: fewest segments within a length
slack, the turn-limited analogue of ``inflection.prune_path``), and corners slide along their legs only as far
as every corner stays within the limit (``turn_kernels.turn_slide_kernel``).

References: the state-lattice idea of searching over (position, heading) (Pivtoraiko, Knepper and Kelly,
"Differentially constrained mobile robot motion planning in state lattices", J. Field Robotics 2009), reduced
to the grid's own moves as headings.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from planners.inflection import PruneParams, turning_points
from planners.metrics import max_vertex_turn_deg
from planners.neighbourhood import move_set
from planners.search import SearchOutcome, SearchResult
from planners.turn_kernels import goal_distance_kernel, turn_dp_kernel, turn_search_kernel, turn_slide_kernel
from planners.world import CollisionChecker, Points3, pitch_ok

__all__ = ["MAX_STATES", "turn_prune", "turn_search", "within_turn_limit"]

MAX_STATES = 6_000_000
"""Largest (node, move) state space searched (14 bytes a state: cost, parent, closed flag, move cache), so at
most about 84 MB; a larger lattice reports ``NO_PATH`` here and the plan stays ``infeasible``."""


def _cos_max(max_turn_deg: float) -> float:
    return math.cos(math.radians(max_turn_deg))


def within_turn_limit(path_enu_m: Points3, max_turn_deg: float) -> bool:
    """Every vertex of the polyline turns by at most ``max_turn_deg`` (as the end check measures it, with its
    1e-6 deg tolerance)."""
    return max_vertex_turn_deg(path_enu_m) <= max_turn_deg + 1e-6


def _turn_table(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], cos_max: float) -> npt.NDArray[np.uint8]:
    """``table[p, q]`` is 1 where the turn from direction ``a[p]`` to ``b[q]`` is within the limit."""
    na = np.linalg.norm(a, axis=1)[:, None]
    nb = np.linalg.norm(b, axis=1)[None, :]
    cos = (a @ b.T) / np.maximum(na * nb, 1e-12)
    return np.ascontiguousarray(cos >= cos_max - 1e-12, dtype=np.uint8)


def _links(checker: CollisionChecker, point: Points3) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Grid nodes near ``point`` joined to it by a flyable segment, and the segment lengths."""
    w = checker.world
    res = w.resolution_m
    tan_pitch = w.tan_pitch
    reach_xy = max(2.0 * res, (1.5 * res / tan_pitch + res) if tan_pitch > 0 else 0.0)
    reach = np.array([reach_xy, reach_xy, 1.5 * res])
    local = (point - w.origin_m) / res
    lo = np.maximum(np.floor(local - reach / res), 0).astype(np.int64)
    hi = np.minimum(np.ceil(local + reach / res), w.shape - 1).astype(np.int64)
    axes = [np.arange(lo[k], hi[k] + 1) for k in range(3)]
    idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    flat = (idx[:, 0] * w.shape[1] + idx[:, 1]) * w.shape[2] + idx[:, 2]
    delta = w.node_position(idx) - point
    horizontal = np.hypot(delta[:, 0], delta[:, 1])
    keep = (
        (w.clearance_m[flat] >= w.r_safe_m - 1e-9)
        & (horizontal <= reach_xy + 1e-9)
        & (np.abs(delta[:, 2]) <= tan_pitch * horizontal + 1e-9)
    )
    flat, idx = flat[keep], idx[keep]
    pos = w.node_position(idx)
    free = checker.segments_free(np.repeat(point[None, :], len(flat), axis=0), pos) if len(flat) else keep[:0]
    cost = np.linalg.norm(pos - point, axis=1)
    return np.asarray(flat[free], dtype=np.int64), np.asarray(cost[free], dtype=np.float64)


def turn_search(
    checker: CollisionChecker,
    start_enu_m: Points3,
    goal_enu_m: Points3,
    max_turn_deg: float,
    *,
    max_expansions: int = 50_000_000,
) -> SearchResult:
    """Shortest path from the exact start to the exact goal over the 26 grid moves (the pitch-limited set of
    ``neighbourhood.move_set``) whose every vertex turns by at most ``max_turn_deg`` (degrees, (0, 180])."""
    if not 0.0 < max_turn_deg <= 180.0:
        raise ValueError(f"max_turn_deg: must be in (0, 180], got {max_turn_deg!r}")
    w = checker.world
    start = np.asarray(start_enu_m, dtype=np.float64)
    goal = np.asarray(goal_enu_m, dtype=np.float64)
    moves = move_set(26, w.max_pitch_deg)
    n_grid = int(np.prod(w.shape))
    empty = np.empty((0, 3))
    if n_grid * len(moves) > MAX_STATES:
        return SearchResult(outcome=SearchOutcome.NO_PATH, path_enu_m=empty, cost_m=math.inf, expansions=0)
    cos_max = _cos_max(max_turn_deg)
    directions = moves.astype(np.float64)
    start_nodes, start_cost = _links(checker, start)
    goal_nodes, goal_cost = _links(checker, goal)
    goal_link = np.full(n_grid, math.inf)
    goal_link[goal_nodes] = goal_cost
    shape = w.shape
    start_idx = np.stack(
        [start_nodes // (shape[1] * shape[2]), (start_nodes // shape[2]) % shape[1], start_nodes % shape[2]], axis=-1
    )
    link_dirs = w.node_position(start_idx).reshape(-1, 3) - start
    direct_ok = pitch_ok(start, goal, w.tan_pitch) and checker.segment_free(start, goal)
    grid = (w.shape, moves, np.linalg.norm(directions, axis=1) * w.resolution_m, w.origin_m, w.resolution_m,
            w.clearance_m)  # fmt: skip
    links = (start_nodes, start_cost, goal_link, float(np.linalg.norm(goal - start)) if direct_ok else math.inf)
    h_node = goal_distance_kernel(grid, goal_link, checker.geo(), w.r_safe_m, w.tan_pitch)
    status, states, expansions = turn_search_kernel(
        grid, links, checker.geo(), w.r_safe_m, w.tan_pitch, _turn_table(directions, directions, cos_max),
        _turn_table(link_dirs, directions, cos_max), cos_max, start, goal, np.int64(max_expansions), h_node,
    )  # fmt: skip
    outcome = SearchOutcome(int(status))
    if outcome is not SearchOutcome.FOUND:
        return SearchResult(outcome=outcome, path_enu_m=empty, cost_m=math.inf, expansions=int(expansions))
    n_states = n_grid * len(moves)
    nodes = np.where(states < n_states, states // len(moves), start_nodes[np.maximum(states - n_states, 0)])
    idx = np.stack([nodes // (shape[1] * shape[2]), (nodes // shape[2]) % shape[1], nodes % shape[2]], axis=-1)
    path = np.vstack([start[None, :], w.node_position(idx).reshape(-1, 3), goal[None, :]])
    cost = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    return SearchResult(outcome=outcome, path_enu_m=path, cost_m=cost, expansions=int(expansions))


def turn_prune(
    path_enu_m: Points3, checker: CollisionChecker, max_turn_deg: float, params: PruneParams, *, slide: bool = True
) -> Points3:
    """A subsequence of a turn-limited path's vertices, same end points, every segment flyable and every new
    corner within ``max_turn_deg``; then corner sliding when it keeps every corner within the limit."""
    path = np.ascontiguousarray(path_enu_m, dtype=np.float64)
    if len(path) <= 2:
        return path.copy()
    index = np.concatenate([[0], turning_points(path, params.turn_threshold_deg), [len(path) - 1]])
    candidates = np.ascontiguousarray(path[index])
    w = checker.world
    limit = w.max_pitch_deg
    tan_pitch = math.inf if limit >= 90.0 else math.tan(math.radians(max(limit - params.pitch_margin_deg, 0.5 * limit)))
    keep = turn_dp_kernel(
        candidates, w.r_safe_m, tan_pitch, w.origin_m, w.resolution_m, checker.geo(), _cos_max(max_turn_deg),
        float(params.length_slack),
    )  # fmt: skip
    pruned = np.asarray(candidates[keep].copy())
    if not slide or len(pruned) <= 2:
        return pruned
    slid = turn_slide_kernel(
        pruned.copy(), w.r_safe_m, tan_pitch, w.origin_m, w.resolution_m, checker.geo(), _cos_max(max_turn_deg), 3, 8
    )
    # a corner slid (nearly) onto its neighbour leaves a vanishing segment: drop it, then judge the merged corner
    gaps = np.linalg.norm(np.diff(slid, axis=0), axis=1)
    slid = slid[np.concatenate([[True], gaps[:-1] >= 1e-6, [True]])]
    if within_turn_limit(slid, max_turn_deg) and checker.check_path(slid):
        return np.asarray(slid)
    return pruned
