"""numba kernel of the improved A* baseline (``astar_improved``): A* over grid cells with a dynamic heuristic
weight, an obstacle-proximity edge penalty, a turn penalty against the parent move and hard turn limits.

The graph is the grid plus the virtual start ``S = N`` and goal ``G = N + 1`` of ``search_kernels``. Edge cost
``c(u, v) = L (1 + beta phi(d_v)) + gamma (theta / pi) L`` with ``phi(d) = max(0, 1 - (d - r) / d_p)``, d_v the
node clearance and theta the heading change from u's parent move; moves turning more than the limit are not
taken. ``f = g + (1 + eps h / h_S) h``. A node's cost depends on its parent's heading, so the search is not exact
over paths (a closed node is final); the source's method is not either.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.search_kernels import clearance_proves_free, distance, position, trace
from planners.world_kernels import segment_free

__all__ = ["improved_astar_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit(cache=True, nogil=True, inline="always")
def _turn(dirs, u, dx, dy, dz, length):
    """Heading change (rad) from u's incoming move to the move (dx, dy, dz); 0 at the start."""
    if dirs[u, 0] == 0.0 and dirs[u, 1] == 0.0 and dirs[u, 2] == 0.0:
        return 0.0
    c = (dirs[u, 0] * dx + dirs[u, 1] * dy + dirs[u, 2] * dz) / length
    return math.acos(min(max(c, -1.0), 1.0))


@njit(cache=True, nogil=True)
def improved_astar_kernel(grid, links, geo, r, start_pt, goal_pt, weights, max_turn_rad, max_expansions):
    """Return ``(status, node ids S..G, expansions)``. ``weights = (eps, beta, d_p, gamma)``; ``grid`` is
    ``(shape, moves, move_len, origin, res, clearance, penalty_clearance)``."""
    shape, moves, _, origin, res, clearance, near = grid
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    start_nodes, _, goal_link, direct_cost = links
    eps, beta, d_p, gamma = weights
    n_grid = clearance.shape[0]
    S, G = n_grid, n_grid + 1
    nx, ny, nz = shape[0], shape[1], shape[2]
    g = np.full(n_grid + 2, math.inf)
    parent = np.full(n_grid + 2, -1, dtype=np.int64)
    closed = np.zeros(n_grid + 2, dtype=np.uint8)
    dirs = np.zeros((n_grid + 2, 3))
    pu = np.empty(3)
    pv = np.empty(3)
    h_start = max(distance(start_pt, goal_pt), 1e-9)
    g[S] = 0.0
    heap = [(h_start * (1 + eps), np.int64(S))]
    expansions = 0
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u] != 0:
            continue
        closed[u] = 1
        if u == G:
            return FOUND, trace(parent, G, S), expansions
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions
        expansions += 1
        position(u, n_grid, shape, origin, res, start_pt, goal_pt, pu)
        # candidate successors: (node, is a grid move m or -1 for a link)
        count = start_nodes.shape[0] + 1 if u == S else moves.shape[0] + 1
        for q in range(count):
            if u == S:
                v = start_nodes[q] if q < start_nodes.shape[0] else G
                if v == G and direct_cost == math.inf:
                    continue
            elif q < moves.shape[0]:
                i, j, k = u // (ny * nz), (u // nz) % ny, u % nz
                ii, jj, kk = i + moves[q, 0], j + moves[q, 1], k + moves[q, 2]
                if ii < 0 or jj < 0 or kk < 0 or ii >= nx or jj >= ny or kk >= nz:
                    continue
                v = (ii * ny + jj) * nz + kk
                if clearance[v] < r - 1e-9:
                    continue
            else:
                if goal_link[u] == math.inf:
                    continue
                v = G
            if closed[v] != 0:
                continue
            position(v, n_grid, shape, origin, res, start_pt, goal_pt, pv)
            dx, dy, dz = pv[0] - pu[0], pv[1] - pu[1], pv[2] - pu[2]
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            theta = _turn(dirs, u, dx, dy, dz, length)
            if theta > max_turn_rad + 1e-9:
                continue
            d_v = near[v] if v < n_grid else near[u]
            phi = max(0.0, 1.0 - (d_v - r) / d_p)
            cost = g[u] + length * (1.0 + beta * phi) + gamma * (theta / math.pi) * length
            if cost >= g[v]:
                continue
            grid_move = u < n_grid and v < n_grid
            if grid_move and not clearance_proves_free(clearance[u], clearance[v], length, r):  # noqa: SIM102
                if not segment_free(pu, pv, r, origin, res, cells, cell_start, cell_items, kinds, params, aabbs,
                                    stamps, scratch):  # fmt: skip
                    continue
            g[v] = cost
            parent[v] = u
            dirs[v, 0], dirs[v, 1], dirs[v, 2] = dx / length, dy / length, dz / length
            h = distance(pv, goal_pt)
            heapq.heappush(heap, (cost + (1.0 + eps * h / h_start) * h, v))
    return NO_PATH, np.empty(0, dtype=np.int64), expansions
