"""numba kernel of the bidirectional A* search with average potentials.

Follows NOTES.md (Sec. 2.2), not the paper's eq. 5: front-to-end average potentials (Ikeda et al. 1994; Goldberg
and Harrelson, "Computing the shortest path: A* search meets graph theory", SODA 2005)
``p_f(v) = (h_t(v) - h_s(v)) / 2`` and ``p_r = -p_f`` with ``h_t`` (to the goal) and ``h_s`` (to the start)
the Euclidean or octile bounds of ``search_kernels.heuristic``; keys are ``g + p``. ``mu`` is the best
``g_f(v) + g_r(v)`` over nodes labelled by both sides (updated whenever either side improves a label), and the
search stops when ``key_f(top_f) + key_r(top_r) >= mu``: the potentials sum to zero, so this is bidirectional
Dijkstra's rule on the reduced costs, and the path is optimal. The side with the smaller top key is expanded.
Keys are rounded to 1e-9 m so that equally short paths tie. Which of the many optimal grid paths is returned
decides what pruning can make of it. Queue ties prefer the node nearer the side's own target (smaller ``h_t``
forward, ``h_s`` backward: plain A*'s rule); preferring nodes near the straight start-goal segment instead
returned, on paper-map4, an optimal path that DP pruning leaves with 9 turning points (7 now, as after plain A*).
Equally short meetings prefer the node nearer that segment (smaller ``h_s + h_t``): of several optimal grid
paths this keeps the one that prunes shortest (measured 38.4 m against 40.9 m on a climb). Either queue running
empty ends the search. The g-values of both sides live in flat arrays, so meeting tests are O(1).
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.search_kernels import distance, expand_grid, expand_virtual, heuristic, position, trace

__all__ = ["bidirectional_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit(cache=True, inline="always")
def _potential(pv, start_pt, goal_pt, delta_start, delta_goal):
    return 0.5 * (heuristic(pv, goal_pt, delta_goal) - heuristic(pv, start_pt, delta_start))


@njit(cache=True, inline="always")
def _quantise(key):
    """Keys rounded to 1e-9 m, so that equal-cost paths summed in another order tie exactly."""
    return math.floor(key * 1e9 + 0.5) * 1e-9


@njit(cache=True)
def _clean(heap, closed):
    """Drop stale entries (closed nodes) from the top of a heap."""
    while len(heap) > 0 and closed[heap[0][2]] != 0:
        heapq.heappop(heap)


@njit(cache=True)
def _join(parent_f, parent_r, meet, start, goal):
    """Node ids S..meet from the forward tree, then meet..G from the reverse tree."""
    head = trace(parent_f, meet, start)
    tail = trace(parent_r, meet, goal)[::-1]
    out = np.empty(head.shape[0] + tail.shape[0] - 1, dtype=np.int64)
    out[: head.shape[0]] = head
    out[head.shape[0] :] = tail[1:]
    return out


@njit(cache=True)
def _relax(heap, gs, go, ps, u, out_v, out_c, count, sign, meet_state, n_grid, shape, origin, res, start_pt, goal_pt,
           delta_start, delta_goal, pv):  # fmt: skip
    """Label the improved neighbours of ``u`` on one side, push them, and update the meeting state
    ``[mu, meet, meet_detour]`` where the other side has labelled them too."""
    for q in range(count):
        v = out_v[q]
        cost = gs[u] + out_c[q]
        gs[v] = cost
        ps[v] = u
        position(v, n_grid, shape, origin, res, start_pt, goal_pt, pv)
        hs = heuristic(pv, start_pt, delta_start)
        ht = heuristic(pv, goal_pt, delta_goal)
        detour = distance(pv, start_pt) + distance(pv, goal_pt)
        heapq.heappush(heap, (_quantise(cost + sign * 0.5 * (ht - hs)), ht if sign > 0 else hs, v))
        if go[v] < math.inf:
            through = cost + go[v]
            mu = meet_state[0]
            if through < mu - 1e-9 or (through < mu + 1e-9 and detour < meet_state[2]):
                meet_state[0] = min(mu, through)
                meet_state[1] = v
                meet_state[2] = detour


@njit(cache=True)
def bidirectional_kernel(grid, links, geo, r, start_pt, goal_pt, max_expansions, delta_start, delta_goal):
    """Return ``(status, node ids S..G, expansions)``; status FOUND, NO_PATH or BUDGET."""
    shape, moves, move_len, origin, res, clearance = grid
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    start_link, goal_link, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost = links
    n_grid = clearance.shape[0]
    start, goal = n_grid, n_grid + 1
    g_f, g_r = np.full(n_grid + 2, math.inf), np.full(n_grid + 2, math.inf)
    parent_f, parent_r = np.full(n_grid + 2, -1, dtype=np.int64), np.full(n_grid + 2, -1, dtype=np.int64)
    closed_f, closed_r = np.zeros(n_grid + 2, dtype=np.uint8), np.zeros(n_grid + 2, dtype=np.uint8)
    width = max(moves.shape[0], start_nodes.shape[0], goal_nodes.shape[0]) + 3
    out_v = np.empty(width, dtype=np.int64)
    out_c = np.empty(width)
    pu = np.empty(3)
    pv = np.empty(3)
    g_f[start] = 0.0
    g_r[goal] = 0.0
    key_s = _potential(start_pt, start_pt, goal_pt, delta_start, delta_goal)
    key_g = -_potential(goal_pt, start_pt, goal_pt, delta_start, delta_goal)
    heap_f = [(key_s, 0.0, np.int64(start))]
    heap_r = [(key_g, 0.0, np.int64(goal))]
    meet_state = np.array([math.inf, -1.0, math.inf])  # mu, meeting node, its detour
    expansions = 0
    while True:
        _clean(heap_f, closed_f)
        _clean(heap_r, closed_r)
        if len(heap_f) == 0 or len(heap_r) == 0 or heap_f[0][0] + heap_r[0][0] >= meet_state[0]:
            break
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions
        forward = heap_f[0][0] <= heap_r[0][0]
        heap, gs, go, cs, ps = (
            (heap_f, g_f, g_r, closed_f, parent_f) if forward else (heap_r, g_r, g_f, closed_r, parent_r)
        )
        _, _, u = heapq.heappop(heap)
        cs[u] = 1
        expansions += 1
        if u >= n_grid:
            count = expand_virtual(
                u, gs, cs, out_v, out_c, n_grid, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost
            )
        else:
            count = expand_grid(
                u, gs, cs, out_v, out_c, shape, moves, move_len, origin, res, clearance, r, start_link,
                goal_link, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch, pu, pv,
            )  # fmt: skip
        _relax(heap, gs, go, ps, u, out_v, out_c, count, 1.0 if forward else -1.0, meet_state, n_grid, shape,
               origin, res, start_pt, goal_pt, delta_start, delta_goal, pv)  # fmt: skip
    meet = int(meet_state[1])
    if meet < 0:
        return NO_PATH, np.empty(0, dtype=np.int64), expansions
    return FOUND, _join(parent_f, parent_r, meet, start, goal), expansions
