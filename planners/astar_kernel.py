"""numba kernel of the unidirectional A* search (Hart, Nilsson and Raphael, 1968) over the grid graph.

Euclidean heuristic to the exact goal point, or for unit 26-move sets the tighter octile bound
(``search_kernels.heuristic``); both admissible and consistent. Ties are broken towards the smaller heuristic.
Closed nodes are final, so stale heap entries (a node pushed again with a lower cost) are skipped on pop;
numba's ``heapq`` over tuples measured faster here than an indexed heap.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.search_kernels import expand_grid, expand_virtual, heuristic, position, trace

__all__ = ["astar_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit(cache=True)
def astar_kernel(grid, links, geo, r, start_pt, goal_pt, max_expansions, delta_start, delta_goal):
    """Return ``(status, node ids S..G, expansions)``; status FOUND, NO_PATH or BUDGET."""
    shape, moves, move_len, origin, res, clearance = grid
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    start_link, goal_link, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost = links
    n_grid = clearance.shape[0]
    start, goal = n_grid, n_grid + 1
    g = np.full(n_grid + 2, math.inf)
    parent = np.full(n_grid + 2, -1, dtype=np.int64)
    closed = np.zeros(n_grid + 2, dtype=np.uint8)
    width = max(moves.shape[0], start_nodes.shape[0], goal_nodes.shape[0]) + 3
    out_v = np.empty(width, dtype=np.int64)
    out_c = np.empty(width)
    pu = np.empty(3)
    pv = np.empty(3)
    g[start] = 0.0
    h0 = heuristic(start_pt, goal_pt, delta_goal)
    heap = [(h0, h0, np.int64(start))]
    expansions = 0
    while len(heap) > 0:
        _, _, u = heapq.heappop(heap)
        if closed[u] != 0:
            continue
        closed[u] = 1
        if u == goal:
            return FOUND, trace(parent, goal, start), expansions
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions
        expansions += 1
        if u >= n_grid:
            count = expand_virtual(
                u, g, closed, out_v, out_c, n_grid, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost
            )
        else:
            count = expand_grid(
                u, g, closed, out_v, out_c, shape, moves, move_len, origin, res, clearance, r, start_link,
                goal_link, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch, pu, pv,
            )  # fmt: skip
        for q in range(count):
            v = out_v[q]
            cost = g[u] + out_c[q]
            g[v] = cost
            parent[v] = u
            position(v, n_grid, shape, origin, res, start_pt, goal_pt, pv)
            h = heuristic(pv, goal_pt, delta_goal)
            heapq.heappush(heap, (cost + h, h, v))
    return NO_PATH, np.empty(0, dtype=np.int64), expansions
