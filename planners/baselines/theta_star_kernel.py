"""numba kernels of Theta* and Lazy Theta* in 3-D on the project's grid, with the exact line of sight.

Graph as in ``search_kernels``: grid nodes plus the virtual start ``S = N`` and goal ``G = N + 1``. Line of sight
is ``prune_kernel.visible``: the pitch limit and the exact swept-capsule test against the true shapes.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.prune_kernel import visible
from planners.search_kernels import distance, position, trace

__all__ = ["theta_star_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit(cache=True, nogil=True)
def _successors(u, n_grid, shape, moves, clearance, r, start_nodes, goal_link, direct_ok, out):
    """Grid or virtual neighbours of ``u`` (links of S and to G included); returns their count."""
    S, G = n_grid, n_grid + 1
    n = 0
    if u == S:
        for q in range(start_nodes.shape[0]):
            out[n] = start_nodes[q]
            n += 1
        if direct_ok:
            out[n] = G
            n += 1
        return n
    if u == G:
        return 0
    nx, ny, nz = shape[0], shape[1], shape[2]
    i, j, k = u // (ny * nz), (u // nz) % ny, u % nz
    for m in range(moves.shape[0]):
        ii, jj, kk = i + moves[m, 0], j + moves[m, 1], k + moves[m, 2]
        if ii < 0 or jj < 0 or kk < 0 or ii >= nx or jj >= ny or kk >= nz:
            continue
        v = (ii * ny + jj) * nz + kk
        if clearance[v] >= r - 1e-9:
            out[n] = v
            n += 1
    if goal_link[u] < math.inf:
        out[n] = G
        n += 1
    return n


@njit(cache=True, nogil=True)
def theta_star_kernel(grid, links, geo, r, tan_pitch, start_pt, goal_pt, lazy, max_expansions):
    """Return ``(status, node ids S..G, expansions)``.

    Theta* (Nash, Daniel, Koenig & Felner, AAAI 2007): a successor v of u takes u's parent as its own when that
    parent sees v, else u. Lazy Theta* (Nash, Koenig & Tovey, AAAI 2010) assumes the parent's line of sight when
    v is generated and checks it only when v is expanded, falling back to the best closed neighbour.
    Moves and links are checked segments (``visible``) before a node is reached through them.
    """
    shape, moves, origin, res, clearance = grid
    start_nodes, start_is_linked, goal_link, direct_ok = links
    n_grid = clearance.shape[0]
    S, G = n_grid, n_grid + 1
    g = np.full(n_grid + 2, math.inf)
    parent = np.full(n_grid + 2, -1, dtype=np.int64)
    closed = np.zeros(n_grid + 2, dtype=np.uint8)
    out = np.empty(max(moves.shape[0], start_nodes.shape[0]) + 2, dtype=np.int64)
    pa = np.empty(3)
    pb = np.empty(3)
    pc = np.empty(3)
    g[S] = 0.0
    parent[S] = S
    heap = [(distance(start_pt, goal_pt), np.int64(S))]
    expansions = 0
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u] != 0:
            continue
        position(u, n_grid, shape, origin, res, start_pt, goal_pt, pb)
        if lazy and u != S:
            position(parent[u], n_grid, shape, origin, res, start_pt, goal_pt, pa)
            if not visible(pa, pb, r, tan_pitch, origin, res, geo):
                _repair(u, g, parent, closed, n_grid, shape, moves, clearance, r, start_nodes, start_is_linked,
                        goal_link, direct_ok, origin, res, start_pt, goal_pt, geo, tan_pitch, out, pb, pc)  # fmt: skip
        closed[u] = 1
        if u == G:
            return FOUND, trace(parent, G, S), expansions
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions
        expansions += 1
        p = parent[u]
        position(p, n_grid, shape, origin, res, start_pt, goal_pt, pa)
        count = _successors(u, n_grid, shape, moves, clearance, r, start_nodes, goal_link, direct_ok, out)
        for q in range(count):
            v = out[q]
            if closed[v] != 0:
                continue
            position(v, n_grid, shape, origin, res, start_pt, goal_pt, pc)
            via_parent = g[p] + distance(pa, pc)
            if lazy:
                if via_parent < g[v]:
                    if not _reachable(u, v, g, pb, pc, r, tan_pitch, origin, res, geo):
                        continue
                    g[v] = via_parent
                    parent[v] = p
                    heapq.heappush(heap, (via_parent + distance(pc, goal_pt), v))
                continue
            if via_parent < g[v] and visible(pa, pc, r, tan_pitch, origin, res, geo):
                g[v] = via_parent
                parent[v] = p
                heapq.heappush(heap, (via_parent + distance(pc, goal_pt), v))
                continue
            via_u = g[u] + distance(pb, pc)
            if via_u < g[v] and visible(pb, pc, r, tan_pitch, origin, res, geo):
                g[v] = via_u
                parent[v] = u
                heapq.heappush(heap, (via_u + distance(pc, goal_pt), v))
    return NO_PATH, np.empty(0, dtype=np.int64), expansions


@njit(cache=True, nogil=True, inline="always")
def _reachable(u, v, g, pb, pc, r, tan_pitch, origin, res, geo):
    """Lazy Theta* only generates v through a flyable move u -> v, so a repair can always fall back to u."""
    return visible(pb, pc, r, tan_pitch, origin, res, geo)


@njit(cache=True, nogil=True)
def _repair(u, g, parent, closed, n_grid, shape, moves, clearance, r, start_nodes, start_is_linked, goal_link,
            direct_ok, origin, res, start_pt, goal_pt, geo, tan_pitch, out, pu, pn):  # fmt: skip
    """Lazy Theta*'s SetVertex: the parent does not see u, so take the best closed neighbour that does."""
    g[u] = math.inf
    if u == n_grid + 1:  # the goal: its neighbours are the linked grid nodes and, if linked, the start
        for n in range(n_grid):
            if goal_link[n] < math.inf and closed[n] != 0:
                _try(u, n, g, parent, n_grid, shape, origin, res, start_pt, goal_pt, geo, r, tan_pitch, pu, pn)
        if direct_ok:
            _try(u, n_grid, g, parent, n_grid, shape, origin, res, start_pt, goal_pt, geo, r, tan_pitch, pu, pn)
        return
    count = _successors(u, n_grid, shape, moves, clearance, r, start_nodes, goal_link, direct_ok, out)
    for q in range(count):
        n = out[q]
        if n != n_grid + 1 and closed[n] != 0:
            _try(u, n, g, parent, n_grid, shape, origin, res, start_pt, goal_pt, geo, r, tan_pitch, pu, pn)
    if start_is_linked[u] != 0:
        _try(u, n_grid, g, parent, n_grid, shape, origin, res, start_pt, goal_pt, geo, r, tan_pitch, pu, pn)


@njit(cache=True, nogil=True, inline="always")
def _try(u, n, g, parent, n_grid, shape, origin, res, start_pt, goal_pt, geo, r, tan_pitch, pu, pn):
    position(n, n_grid, shape, origin, res, start_pt, goal_pt, pn)
    cost = g[n] + distance(pn, pu)
    if cost < g[u] and visible(pn, pu, r, tan_pitch, origin, res, geo):
        g[u] = cost
        parent[u] = n
