"""numba kernel of the unidirectional A* search (Hart, Nilsson and Raphael, 1968) over the grid graph.

Euclidean heuristic to the exact goal point, or for unit 26-move sets the tighter octile bound
(``search_kernels.heuristic``); both admissible and consistent. Ties are broken towards the smaller heuristic,
then the smaller node id. Closed nodes are final, so stale heap entries (a node pushed again with a lower cost)
are skipped on pop. The open list is ``heap_kernel``'s array heap (the order of ``heapq`` over tuples, faster).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.heap_kernel import heap_grow, heap_new, heap_take, heap_update, insert_entry
from planners.nrt_free import njit_no_refcount, njit_no_refcount_inline
from planners.search_kernels import (
    CLOSED,
    OPEN,
    UNSEEN,
    expand_grid,
    expand_virtual,
    heuristic,
    heuristic_at,
    padded_position,
    trace,
)

__all__ = ["astar_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2


@njit_no_refcount_inline
def _relax(heap, size, u, g, state, parent, pos, n_grid, start_pt, goal_pt, delta_goal, out_v, out_c, out_p, count):
    """Label the ``count`` improved neighbours of ``u`` (``out_v``, ``out_c``, ``out_p``) and push them; return
    the heap's new size."""
    zero = n_grid - n_grid  # the label offset, typed as the bidirectional search's (one compiled expansion for both)
    start, goal = n_grid, n_grid + 1
    gu = g[u]
    for q in range(count):
        v = out_v[q]
        cost = gu + out_c[q]
        g[v] = cost
        was_open = state[v] == OPEN
        state[v] = OPEN
        parent[v] = u
        if v == start:
            h = heuristic(start_pt, goal_pt, delta_goal)
        elif v == goal:
            h = heuristic(goal_pt, goal_pt, delta_goal)
        else:  # scalars, not the row view out_p[q]
            h = heuristic_at(out_p[q, 0], out_p[q, 1], out_p[q, 2], goal_pt, delta_goal)
        # a lower label of an open node moves its entry up (``heap_kernel.heap_lower``), else a push
        size = heap_update(heap, size, cost + h, h, v, pos, zero, was_open)
    return size


@njit(cache=True, nogil=True)
def astar_kernel(grid, links, geo, r, start_pt, goal_pt, max_expansions, delta_start, delta_goal, g, parent, state,
                 pos):  # fmt: skip
    """Return ``(status, node ids S..G, expansions)``; status FOUND, NO_PATH or BUDGET. ``g``, ``parent``,
    ``state`` and ``pos`` (the heap rows of the nodes) are work arrays of at least ``N + 2`` entries, of any
    content (``search.work_arrays``)."""
    moves, clearance = grid[2], grid[7]
    start_nodes, goal_nodes = links[2], links[4]
    n_grid = clearance.shape[0]
    start, goal = n_grid, n_grid + 1
    # g and parent are read only where state is OPEN or CLOSED, so never before they are written
    for q in range(n_grid + 2):
        state[q] = UNSEEN
    width = max(moves.shape[0], start_nodes.shape[0], goal_nodes.shape[0]) + 3
    out_v = np.empty(width, dtype=np.int64)
    out_c = np.empty(width)
    out_p = np.empty((width, 3))
    pu = np.empty(3)
    pv = np.empty(3)
    g[start] = 0.0
    state[start] = OPEN
    h0 = heuristic(start_pt, goal_pt, delta_goal)
    heap = heap_new(4 * width)
    base = n_grid - n_grid  # pos offset, typed as n_grid (a literal 0 compiles the heap calls again)
    size = insert_entry(heap, base, h0, h0, start, pos, base)
    sizes = np.empty(2, dtype=np.int64)  # heap size and expansions, carried across _run's returns
    sizes[0], sizes[1] = size, 0
    while True:
        code = _run(heap, sizes, g, state, parent, pos, grid, links, geo, r, start_pt, goal_pt, max_expansions,
                    delta_goal, out_v, out_c, out_p, pu, pv, width)  # fmt: skip
        if code != _GROW:
            break
        heap = heap_grow(heap)
    if code == FOUND:
        return FOUND, trace(parent, goal, start), sizes[1]
    return code, np.empty(0, dtype=np.int64), sizes[1]


_GROW = 3
"""The code of ``_run`` beside the statuses: the heap needs room for the next expansion's pushes."""


@njit_no_refcount
def _run(heap, sizes, g, state, parent, pos, grid, links, geo, r, start_pt, goal_pt, max_expansions, delta_goal, out_v,
         out_c, out_p, pu, pv, width):  # fmt: skip
    """The search loop (``astar_kernel``) from the heap size and expansion count in ``sizes`` until it ends
    (``FOUND``, ``NO_PATH``, ``BUDGET``) or the heap needs room for the pushes (``_GROW``: the
    caller grows it and calls again; this function allocates nothing). One function without reference counting
    with the pop, the expansion and the relaxation inlined into it directly (see ``bidirectional_kernel._run``)."""
    pshape, pad, moves, offsets, move_len, origin, res, clearance = grid
    cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch = geo
    start_index, goal_index, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost = links
    n_grid = clearance.shape[0]
    goal = n_grid + 1
    base = n_grid - n_grid
    size, expansions = sizes[0], sizes[1]
    code = NO_PATH
    while size > 0:
        if size - 1 + width > heap.shape[0]:  # room for the pushes after the next take (more room changes nothing)
            code = _GROW
            break
        u, size = heap_take(heap, size, pos, base)
        if state[u] == CLOSED:  # a guard: an improved node's entry is lowered, not pushed again
            continue
        state[u] = CLOSED
        if u == goal:
            code = FOUND
            break
        if expansions >= max_expansions:
            code = BUDGET
            break
        expansions += 1
        if u >= n_grid:
            count = expand_virtual(
                u, g, state, base, out_v, out_c, n_grid, start_nodes, start_cost, goal_nodes, goal_cost, direct_cost
            )
            for q in range(count):
                padded_position(out_v[q], n_grid, pshape, pad, origin, res, start_pt, goal_pt, out_p[q])
        else:
            count = expand_grid(
                u, g, state, base, out_v, out_c, out_p, pshape, pad, moves, offsets, move_len, origin, res,
                clearance, r, start_index, start_cost, goal_index, goal_cost, cells, cell_start, cell_items, kinds,
                params, aabbs, stamps, scratch, pu, pv,
            )  # fmt: skip
        size = _relax(heap, size, u, g, state, parent, pos, n_grid, start_pt, goal_pt, delta_goal, out_v, out_c, out_p,
                      count)  # fmt: skip
    sizes[0], sizes[1] = size, expansions
    return code
