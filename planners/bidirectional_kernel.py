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
empty ends the search. The g-values of both sides live in flat arrays, so meeting tests are O(1). The open
lists are ``heap_kernel``'s array heaps (the order of ``heapq`` over tuples, faster).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.heap_kernel import heap_grow, heap_new, heap_take, heap_update
from planners.nrt_free import njit_no_refcount, njit_no_refcount_inline
from planners.search_kernels import (
    CLOSED,
    OPEN,
    UNSEEN,
    expand_grid,
    expand_virtual,
    heuristic,
    octile_to,
    padded_position,
)

__all__ = ["bidirectional_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit(cache=True, nogil=True, inline="always")
def _bound(euclid, x, y, z, target, delta):
    """``search_kernels.heuristic`` at ``(x, y, z)`` given the Euclidean distance already computed."""
    if delta < 0.0:
        return euclid
    return max(euclid, octile_to(x, y, z, target) - delta)


@njit(cache=True, nogil=True, inline="always")
def _distance_to(x, y, z, b):
    """``search_kernels.distance`` from the point ``(x, y, z)``."""
    dx = x - b[0]
    dy = y - b[1]
    dz = z - b[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True, inline="always")
def _potential(pv, start_pt, goal_pt, delta_start, delta_goal):
    return 0.5 * (heuristic(pv, goal_pt, delta_goal) - heuristic(pv, start_pt, delta_start))


@njit(cache=True, nogil=True, inline="always")
def _quantise(key):
    """Keys rounded to 1e-9 m, so that equal-cost paths summed in another order tie exactly."""
    return math.floor(key * 1e9 + 0.5) * 1e-9


@njit(cache=True, nogil=True, inline="always")
def _join(parent, m, meet, start, goal):
    """Node ids S..meet from the forward tree (``parent[v]``), then meet..G from the reverse tree
    (``parent[m + v]``). Inlined, with its own loops: as a call to ``search_kernels.trace_from`` twice, the two
    functions compiled on a fresh checkout for 0.3 s."""
    head, v = 1, meet
    while v != start:
        v = parent[v]
        head += 1
    tail, v = 1, meet
    while v != goal:
        v = parent[m + v]
        tail += 1
    out = np.empty(head + tail - 1, dtype=np.int64)
    v = meet
    for q in range(head - 1, -1, -1):
        out[q] = v
        if q > 0:
            v = parent[v]
    v = meet
    for q in range(head, head + tail - 1):
        v = parent[m + v]
        out[q] = v
    return out


@njit_no_refcount_inline
def _relax(heap, size, g, state, parent, pos, bs, bo, u, out_v, out_c, out_p, count, sign, meet_state, n_grid,
           start_pt, goal_pt, delta_start, delta_goal):  # fmt: skip
    """Label the improved neighbours of ``u`` on one side (its nodes at ``bs + v`` of ``g``, ``state`` and
    ``parent``; the other side's at ``bo + v``), push them, and update the meeting state ``[mu, meet,
    meet_detour]`` where the other side has labelled them too; return the heap's new size."""
    gu = g[bs + u]
    for q in range(count):
        v = out_v[q]
        cost = gu + out_c[q]
        g[bs + v] = cost
        was_open = state[bs + v] == OPEN
        state[bs + v] = OPEN
        parent[bs + v] = u
        if v == n_grid:
            x, y, z = start_pt[0], start_pt[1], start_pt[2]
        elif v == n_grid + 1:
            x, y, z = goal_pt[0], goal_pt[1], goal_pt[2]
        else:  # scalars, not the row view out_p[q]: a view costs two atomic reference counts
            x, y, z = out_p[q, 0], out_p[q, 1], out_p[q, 2]
        es = _distance_to(x, y, z, start_pt)
        et = _distance_to(x, y, z, goal_pt)
        hs = _bound(es, x, y, z, start_pt, delta_start)
        ht = _bound(et, x, y, z, goal_pt, delta_goal)
        detour = es + et
        key = _quantise(cost + sign * 0.5 * (ht - hs))
        # a lower label of an open node moves its entry up (``heap_kernel.heap_lower``), else a push
        size = heap_update(heap, size, key, ht if sign > 0 else hs, v, pos, bs, was_open)
        if state[bo + v] != UNSEEN:
            through = cost + g[bo + v]
            mu = meet_state[0]
            if through < mu - 1e-9 or (through < mu + 1e-9 and detour < meet_state[2]):
                meet_state[0] = min(mu, through)
                meet_state[1] = v
                meet_state[2] = detour
    return size


_GROW_F = 3
_GROW_R = 4
"""Codes of ``_run`` beside ``FOUND`` (the search ended; the meeting state says whether it met) and ``BUDGET``:
a heap needs room for the next expansion's pushes."""


@njit_no_refcount
def _run(heap_f, heap_r, sizes, g, state, parent, pos, m, grid, links, geo, r, start_pt, goal_pt, max_expansions,
         delta_start, delta_goal, meet_state, out_v, out_c, out_p, pu, pv, width):  # fmt: skip
    """The search loop (``bidirectional_kernel``) from the heap sizes and expansion count in ``sizes`` until it
    ends (``FOUND``: a queue ran empty or the stop rule holds; ``BUDGET``) or a heap needs room for the pushes
    (``_GROW_F``, ``_GROW_R``: the caller grows it and calls again; this function allocates nothing). One
    function without reference counting with the pop, the expansion and the relaxation inlined: called per
    expansion, a step's arguments (each array a struct of seven words) were pushed onto the stack and read back
    every time. They are inlined here, not through a step function inlined in turn: numba copies an inlined
    function's IR block by block with its whole scope (quadratic in its size), so a step holding the expansion
    and the relaxation cost their copies twice over (about 2 s of a fresh checkout's compile time)."""
    pshape, pad, moves, offsets, move_len, origin, res, clearance = grid
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    start_index, goal_index, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost = links
    n_grid = clearance.shape[0]
    zero = m - m  # the forward side's offset, typed as m is
    size_f, size_r, expansions = sizes[0], sizes[1], sizes[2]
    code = FOUND
    while True:
        # the heaps hold open nodes only (a node is closed when popped, never pushed again, and an improved one's
        # entry is lowered in place), so the tops need no cleaning
        if size_f == 0 or size_r == 0 or heap_f[0, 0] + heap_r[0, 0] >= meet_state[0]:
            break
        if expansions >= max_expansions:
            code = BUDGET
            break
        # one inlined expansion with plain int offsets: a literal 0 here compiled it (and all it calls) twice
        if heap_f[0, 0] <= heap_r[0, 0]:
            if size_f + width > heap_f.shape[0]:  # room for the pushes first: the loop allocates nothing
                code = _GROW_F
                break
            heap, size, bs, bo, sign = heap_f, size_f, zero, m, 1.0
        else:
            if size_r + width > heap_r.shape[0]:
                code = _GROW_R
                break
            heap, size, bs, bo, sign = heap_r, size_r, m, zero, -1.0
        expansions += 1
        u, size = heap_take(heap, size, pos, bs)
        state[bs + u] = CLOSED
        if u >= n_grid:
            count = expand_virtual(
                u, g, state, bs, out_v, out_c, n_grid, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost
            )
            for q in range(count):
                padded_position(out_v[q], n_grid, pshape, pad, origin, res, start_pt, goal_pt, out_p[q])
        else:
            count = expand_grid(
                u, g, state, bs, out_v, out_c, out_p, pshape, pad, moves, offsets, move_len, origin, res, clearance,
                r, start_index, start_cost, goal_index, goal_cost, cells, cell_start, cell_items, kinds, params, aabbs,
                stamps, scratch, pu, pv,
            )  # fmt: skip
        size = _relax(heap, size, g, state, parent, pos, bs, bo, u, out_v, out_c, out_p, count, sign, meet_state,
                      n_grid, start_pt, goal_pt, delta_start, delta_goal)  # fmt: skip
        if bs == zero:
            size_f = size
        else:
            size_r = size
    sizes[0], sizes[1], sizes[2] = size_f, size_r, expansions
    return code


@njit(cache=True, nogil=True)
def bidirectional_kernel(grid, links, geo, r, start_pt, goal_pt, max_expansions, delta_start, delta_goal, g, parent,
                         state, pos):  # fmt: skip
    """Return ``(status, node ids S..G, expansions)``; status FOUND, NO_PATH or BUDGET.

    ``g``, ``parent``, ``state`` and ``pos`` (the heaps' rows of their nodes) are work arrays of at least
    ``2 (N + 2)`` entries for the N nodes of the padded grid, of any content (``search.work_arrays``: a thread's
    searches reuse them; fresh arrays of a large lattice cost more in page faults than the search's first
    expansions).
    """
    moves, clearance = grid[2], grid[7]
    start_nodes, goal_nodes = links[2], links[4]
    n_grid = clearance.shape[0]
    start, goal = n_grid, n_grid + 1
    # Both sides in one array each (forward node v at v, reverse at m + v), so that no array is rebound per
    # expansion. g and parents are read only where the side's state is OPEN or CLOSED, so never before they
    # are written.
    m = n_grid + 2
    for q in range(2 * m):
        state[q] = UNSEEN
    width = max(moves.shape[0], start_nodes.shape[0], goal_nodes.shape[0]) + 3
    out_v = np.empty(width, dtype=np.int64)
    out_c = np.empty(width)
    out_p = np.empty((width, 3))
    pu = np.empty(3)
    pv = np.empty(3)
    g[start] = 0.0
    g[m + goal] = 0.0
    state[start] = OPEN
    state[m + goal] = OPEN
    key_s = _potential(start_pt, start_pt, goal_pt, delta_start, delta_goal)
    key_g = -_potential(goal_pt, start_pt, goal_pt, delta_start, delta_goal)
    heap_f, heap_r = heap_new(4 * width), heap_new(4 * width)
    # the first entries written in place (what a push into an empty heap does: one inlined push less to compile)
    heap_f[0, 0], heap_f[0, 1], heap_f[0, 2] = key_s, 0.0, float(start)
    heap_r[0, 0], heap_r[0, 1], heap_r[0, 2] = key_g, 0.0, float(goal)
    pos[start] = 0
    pos[m + goal] = 0
    meet_state = np.empty(3)  # mu, meeting node, its detour (not np.array of a list: another constructor to compile)
    meet_state[0], meet_state[1], meet_state[2] = math.inf, -1.0, math.inf
    sizes = np.empty(3, dtype=np.int64)  # heap sizes and expansions, carried across _run's returns
    sizes[0], sizes[1], sizes[2] = 1, 1, 0
    while True:
        code = _run(heap_f, heap_r, sizes, g, state, parent, pos, m, grid, links, geo, r, start_pt, goal_pt,
                    max_expansions, delta_start, delta_goal, meet_state, out_v, out_c, out_p, pu, pv,
                    width)  # fmt: skip
        if code == _GROW_F:
            heap_f = heap_grow(heap_f)
        elif code == _GROW_R:
            heap_r = heap_grow(heap_r)
        else:
            break
    expansions = sizes[2]
    if code == BUDGET:
        return BUDGET, np.empty(0, dtype=np.int64), expansions
    meet = int(meet_state[1])
    if meet < 0:
        return NO_PATH, np.empty(0, dtype=np.int64), expansions
    return FOUND, _join(parent, m, meet, start, goal), expansions
