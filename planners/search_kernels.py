"""numba kernels shared by the grid searches: node positions, the move test and the expansion of one node.

The search graph is the grid (node ``(i * ny + j) * nz + k``) plus two virtual nodes, ``S = N`` at the exact
start point and ``G = N + 1`` at the exact goal point, joined to nearby grid nodes by checked segments (and to
each other when the straight segment is flyable). Edge costs are Euclidean lengths. A move is tested lazily, only
when it would improve the neighbour's cost: first the neighbour's clearance, then the clearance-field proof, and
only then the exact capsule test against the true shapes.

The A* and bidirectional searches run on the grid grown by a border of never-free nodes (``pad_clearance``), so
a neighbour is ``u + offset`` with one precomputed flat offset per move and no bounds test; their node ids are
ids of that padded grid (``S = N``, ``G = N + 1`` for its N nodes) and ``search.grid_search`` maps them back.

The searches receive three tuples, and each expansion step (compiled without reference counting,
``planners.nrt_free``: with it, every array passed or unpacked cost an atomic operation, which is what made
passing tuples through the hot calls measure twice as slow) unpacks them once:
``grid = (pshape, pad, moves, offsets, move_len, origin, res, padded clearance)``,
``links = (start_index, goal_index, start_nodes, start_node_cost, goal_nodes, goal_node_cost, direct_cost)`` and
``geo = (cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch)``.

Each search's loop is one such function (``_run`` of ``astar_kernel`` and ``bidirectional_kernel``) into which the
pop, ``expand_grid`` and the relaxation are inlined (``nrt_free.njit_no_refcount_inline``): as calls, each
expansion pushed their arguments (each array a struct of seven words, about 60 words per call) onto the stack and
read them back; inlined, the searches took 0.67-0.73x the time (side by side, paper maps 4-6), with the same
paths node for node. They are inlined into the loop directly, not through a step function inlined in turn: numba
inlines by copying the callee's IR block by block, each block with the whole scope of its variables, so the cost
grows with the square of what is inlined, and a step holding the expansion and the relaxation cost their copies
twice over (the bidirectional loop compiled in 4.8 s of CPU with the step, 2.8 s without). The exact move test
(``_block_blocked``) stays a call: inlined, it cost 2 s more compile time on a fresh checkout and measured no
faster.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planners.geometry import segment_distance
from planners.nrt_free import njit_no_refcount, njit_no_refcount_inline
from planners.world_kernels import segment_free

__all__ = [
    "CLOSED",
    "OPEN",
    "UNSEEN",
    "clearance_proves_free",
    "copy3",
    "distance",
    "expand_grid",
    "expand_virtual",
    "heuristic",
    "heuristic_at",
    "link_nodes",
    "octile",
    "octile_slack",
    "octile_to",
    "pad_clearance",
    "padded_path",
    "padded_position",
    "position",
    "trace",
    "trace_from",
]

_EPS = 1e-9
UNSEEN = 0
"""Node states of the searches (one uint8 per node, allocated zeroed: no label array has to be filled with
``inf`` first, which cost 17.6 MB of writes per array on a 200 x 200 x 50 lattice)."""
OPEN = 1
CLOSED = 2


@njit(cache=True, nogil=True, inline="always")
def copy3(src, out):
    """``out[:] = src`` for 3-vectors, written out: numba's slice assignment compiles a broadcasting machine
    (seconds of compile time per call site)."""
    out[0] = src[0]
    out[1] = src[1]
    out[2] = src[2]


@njit(cache=True, nogil=True, inline="always")
def position(v, n_grid, shape, origin, res, start_pt, goal_pt, out):
    """Write the ENU position of node ``v`` into ``out``."""
    if v == n_grid:
        copy3(start_pt, out)
    elif v == n_grid + 1:
        copy3(goal_pt, out)
    else:
        ny, nz = shape[1], shape[2]
        out[0] = origin[0] + (v // (ny * nz)) * res
        out[1] = origin[1] + ((v // nz) % ny) * res
        out[2] = origin[2] + (v % nz) * res


@njit(cache=True, nogil=True, inline="always")
def padded_position(v, n_grid, pshape, pad, origin, res, start_pt, goal_pt, out):
    """Write the ENU position of node ``v`` of the padded grid (``pad_clearance``) into ``out``."""
    if v == n_grid:
        copy3(start_pt, out)
    elif v == n_grid + 1:
        copy3(goal_pt, out)
    else:
        py, pz = pshape[1], pshape[2]
        out[0] = origin[0] + (v // (py * pz) - pad) * res
        out[1] = origin[1] + ((v // pz) % py - pad) * res
        out[2] = origin[2] + (v % pz - pad) * res


@njit(cache=True, nogil=True)
def padded_path(nodes, pshape, pad, origin, res, start_pt, goal_pt):
    """The ENU points ``(n, 3)`` of a search's path ``S, ..., G`` of padded-grid ids and its length (m): the exact
    start and goal at the ends, the grid nodes at ``origin + index * res`` (the operations of
    ``World.node_position``, so the same bits); the length summed segment by segment (numpy's pairwise sum may
    differ in the last bits). One call instead of the numpy steps it replaced (40-90 us per search on
    paper-map4)."""
    n = nodes.shape[0]
    out = np.empty((n, 3))
    py, pz = pshape[1], pshape[2]
    for q in range(1, n - 1):
        v = nodes[q]
        out[q, 0] = origin[0] + float(v // (py * pz) - pad) * res
        out[q, 1] = origin[1] + float((v // pz) % py - pad) * res
        out[q, 2] = origin[2] + float(v % pz - pad) * res
    copy3(start_pt, out[0])
    copy3(goal_pt, out[n - 1])
    length = 0.0
    for q in range(1, n):
        dx = out[q, 0] - out[q - 1, 0]
        dy = out[q, 1] - out[q - 1, 1]
        dz = out[q, 2] - out[q - 1, 2]
        length += math.sqrt(dx * dx + dy * dy + dz * dz)
    return out, length


@njit(cache=True, nogil=True, inline="always")
def distance(a, b):
    """Euclidean distance between two 3-vectors."""
    dx = a[0] - b[0]
    dy = a[1] - b[1]
    dz = a[2] - b[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True, inline="always")
def octile(a, b):
    """The 26-neighbourhood grid distance between two points (exact for unobstructed 26-move paths):
    ``d1 + (sqrt 2 - 1) d2 + (sqrt 3 - sqrt 2) d3`` for the sorted absolute coordinate differences."""
    return octile_to(a[0], a[1], a[2], b)


@njit(cache=True, nogil=True, inline="always")
def octile_to(px, py, pz, b):
    """``octile`` from the point ``(px, py, pz)``."""
    x = abs(px - b[0])
    y = abs(py - b[1])
    z = abs(pz - b[2])
    hi = max(x, y, z)
    lo = min(x, y, z)
    mid = x + y + z - hi - lo
    return hi + 0.41421356237309515 * mid + 0.31783724519578205 * lo


@njit(cache=True, nogil=True, inline="always")
def heuristic(p, target, delta):
    """Admissible, consistent cost-to-go estimate from ``p`` to the exact ``target``.

    ``delta < 0``: Euclidean distance. ``delta >= 0`` (unit 26-move sets only): also the octile distance less
    ``delta``, the largest amount by which the octile distance from a linked node to the target exceeds that
    link's length. Octile is a norm that equals every unit move's length, so ``octile(v, t) - delta`` bounds
    the cost through any link from below; the larger of two consistent bounds is consistent.
    """
    return heuristic_at(p[0], p[1], p[2], target, delta)


@njit(cache=True, nogil=True, inline="always")
def heuristic_at(x, y, z, target, delta):
    """``heuristic`` from the point ``(x, y, z)``."""
    dx = x - target[0]
    dy = y - target[1]
    dz = z - target[2]
    e = math.sqrt(dx * dx + dy * dy + dz * dz)
    if delta < 0.0:
        return e
    return max(e, octile_to(x, y, z, target) - delta)


@njit(cache=True, nogil=True)
def octile_slack(point, nodes, shape, origin, res):
    """The largest excess (m, at least 0) of the octile distance over the Euclidean length among the links from
    ``point`` to the grid nodes ``nodes`` (flat ids): with it, ``octile(v, point) - slack`` bounds the cost through
    any of those links from below (``heuristic``). The operations of the numpy version it replaced, in its order
    (the keys of the search, and so its path, depend on the last bit)."""
    best = 0.0
    ny, nz = shape[1], shape[2]
    for q in range(nodes.shape[0]):
        f = nodes[q]
        x = abs(origin[0] + float(f // (ny * nz)) * res - point[0])
        y = abs(origin[1] + float((f // nz) % ny) * res - point[1])
        z = abs(origin[2] + float(f % nz) * res - point[2])
        lo, mid, hi = x, y, z  # sorted by compare and swap
        if lo > mid:
            lo, mid = mid, lo
        if mid > hi:
            mid, hi = hi, mid
        if lo > mid:
            lo, mid = mid, lo
        octile = hi + (math.sqrt(2.0) - 1.0) * mid + (math.sqrt(3.0) - math.sqrt(2.0)) * lo
        best = max(best, octile - math.sqrt(lo * lo + mid * mid + hi * hi))
    return best


@njit(cache=True, nogil=True, inline="always")
def clearance_proves_free(cu, cv, length, r):
    """The capsule of radius ``r`` about a segment lies in the union of the balls of radii ``cu``, ``cv`` about
    its end points (which no obstacle enters), so the segment is free.

    For a point at axial position x on the segment, its distance to the boundary of the union of the two balls is
    its distance to their intersection circle, ``sqrt((x - x0)^2 + rho^2)`` with
    ``x0 = (L^2 + cu^2 - cv^2) / (2 L)`` and ``rho^2 = cu^2 - x0^2``; the minimum over the segment is ``rho``
    when ``0 <= x0 <= L`` and the end clearance otherwise. The tolerance matches the exact test's.
    """
    if cu + cv <= length:
        return False
    x0 = (length * length + cu * cu - cv * cv) / (2.0 * length)
    if x0 < 0.0 or x0 > length:
        return min(cu, cv) >= r - _EPS
    return cu * cu - x0 * x0 >= (r - _EPS) * (r - _EPS)


@njit(cache=True, nogil=True, inline="always")
def _add(v, c, gu, g, state, base, out_v, out_c, n):
    """Append ``v`` when it is not closed and the edge improves its label (``g`` is read only where labelled)."""
    sv = state[base + v]
    if sv == UNSEEN or (sv == OPEN and gu + c < g[base + v]):
        out_v[n] = v
        out_c[n] = c
        return n + 1
    return n


@njit(cache=True, nogil=True, inline="always")
def _axis_cells(i, d, cells):
    """The cell range ``[lo, hi]`` a move of ``d`` cells from node ``i`` crosses on one axis (clamped)."""
    if d > 0:
        lo, hi = i, i + d - 1
    elif d < 0:
        lo, hi = i + d, i - 1
    else:
        lo, hi = i, i
    return min(max(lo, 0), cells - 1), min(max(hi, 0), cells - 1)


@njit_no_refcount
def _block_blocked(i, j, k, di, dj, dk, pu, pv, r, cells, cell_start, cell_items, kinds, params, aabbs, scratch):
    """Some obstacle listed in the cells between the move's end nodes comes within ``r`` of the segment.

    Each listed obstacle is first tested by the squared gap between its box and the segment's box against
    ``r^2`` (a conservative filter: the gap is at most the true distance, and a blocking obstacle is nearer than
    ``r - 1e-9``); the segment's box is computed once per move, not per obstacle.
    """
    i0, i1 = _axis_cells(i, di, cells[0])
    j0, j1 = _axis_cells(j, dj, cells[1])
    k0, k1 = _axis_cells(k, dk, cells[2])
    lx, hx = min(pu[0], pv[0]), max(pu[0], pv[0])
    ly, hy = min(pu[1], pv[1]), max(pu[1], pv[1])
    lz, hz = min(pu[2], pv[2]), max(pu[2], pv[2])
    r2 = r * r
    for ci in range(i0, i1 + 1):
        for cj in range(j0, j1 + 1):
            for ck in range(k0, k1 + 1):
                cell = (ci * cells[1] + cj) * cells[2] + ck
                for q in range(cell_start[cell], cell_start[cell + 1]):
                    o = cell_items[q] + 0  # int64 (int32 + 0): one signature of segment_distance for every caller
                    gx = max(aabbs[o, 0] - hx, 0.0, lx - aabbs[o, 3])
                    gy = max(aabbs[o, 1] - hy, 0.0, ly - aabbs[o, 4])
                    gz = max(aabbs[o, 2] - hz, 0.0, lz - aabbs[o, 5])
                    if (
                        gx * gx + gy * gy + gz * gz < r2
                        and segment_distance(pu, pv, kinds[o], params, o, scratch) < r - _EPS
                    ):
                        return True
    return False


@njit(cache=True, nogil=True)
def expand_virtual(u, g, state, base, out_v, out_c, n_grid, start_nodes, start_cost, goal_nodes, goal_cost,
                   direct_cost):  # fmt: skip
    """Neighbours of a virtual node (``S = n_grid`` or ``G = n_grid + 1``) that the edge improves (labels and
    states of node ``v`` at ``base + v``, as in ``expand_grid``)."""
    gu = g[base + u]
    n = 0
    if u == n_grid:
        nodes, costs, other = start_nodes, start_cost, n_grid + 1
    else:
        nodes, costs, other = goal_nodes, goal_cost, n_grid
    for q in range(nodes.shape[0]):
        n = _add(nodes[q], costs[q], gu, g, state, base, out_v, out_c, n)
    if direct_cost < math.inf:
        n = _add(other, direct_cost, gu, g, state, base, out_v, out_c, n)
    return n


@njit(cache=True, nogil=True)
def pad_clearance(clearance, shape, pad, out):
    """Write into ``out`` (at least the padded grid's size; the rest is left alone) the clearance field on the
    grid grown by ``pad`` nodes on every side, with ``-1`` (never free) there.

    The searches index this padded grid, so a move's neighbour is ``u + offset`` with no bounds test: a move
    of at most ``pad`` cells per axis from an inner node lands inside the padded grid, on a padding node at
    worst, which the clearance test rejects. Each entry is written once, in order (a fill of the whole grid
    before the copy of the inner nodes wrote most of it twice); loops, not np.full (each signature of numba's
    array constructors compiles on a fresh checkout, 0.1-0.2 s) nor slice assignments (see ``copy3``).
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    px, py, pz = nx + 2 * pad, ny + 2 * pad, nz + 2 * pad
    for pi in range(px):
        for pj in range(py):
            dst = (pi * py + pj) * pz
            i, j = pi - pad, pj - pad
            if i < 0 or i >= nx or j < 0 or j >= ny:
                for k in range(pz):
                    out[dst + k] = -1.0
                continue
            src = (i * ny + j) * nz
            for k in range(pad):
                out[dst + k] = -1.0
            for k in range(nz):
                out[dst + pad + k] = clearance[src + k]
            for k in range(pad + nz, pz):
                out[dst + k] = -1.0


@njit_no_refcount_inline
def expand_grid(u, g, state, base, out_v, out_c, out_p, pshape, pad, moves, offsets, move_len, origin, res,
                clearance, r, start_index, start_cost, goal_index, goal_cost, cells, cell_start, cell_items, kinds,
                params, aabbs, stamps, scratch, pu, pv):  # fmt: skip
    """Neighbours of grid node ``u`` (an id of the padded grid, ``pad_clearance``) that the move improves and
    whose move is flyable.

    Writes ``(neighbour, edge cost, neighbour position)`` into ``out_v``/``out_c``/``out_p`` and returns their
    count; a node ``u`` joined to S (``n_grid``) or G (``n_grid + 1``) has ``start_index[u] = q + 1`` with the
    edge cost ``start_cost[q]`` (``goal_index``, ``goal_cost``; 0 when not joined). ``state`` is ``UNSEEN``,
    ``OPEN`` (``g`` holds its label) or ``CLOSED`` per node; node ``v``'s are at ``base + v`` (the bidirectional
    search keeps both sides in one array). Tests run cheapest first: neighbour clearance (which rejects the
    padding), closed, cost improvement, the clearance-field proof, the exact capsule test. Compiled without
    reference counting (``_nrt=False``: it allocates nothing), as are the move test and the searches' loops:
    numba counts a reference of every array argument per call and per inlined use, each an atomic operation
    (gdb: 85.7k on one paper-map4 search of 1275 expansions, 6.8k without).
    """
    n_grid = clearance.shape[0]
    py, pz = pshape[1], pshape[2]
    pi = u // (py * pz)
    rem = u - pi * (py * pz)
    pj = rem // pz
    pk = rem - pj * pz
    i, j, k = pi - pad, pj - pad, pk - pad
    pu[0] = origin[0] + i * res
    pu[1] = origin[1] + j * res
    pu[2] = origin[2] + k * res
    cu = clearance[u]
    gu = g[base + u]
    floor = r - _EPS
    free_margin = r + 1e-6
    n = 0
    for m in range(offsets.shape[0]):
        v = u + offsets[m]
        cv = clearance[v]
        if cv < floor:
            continue
        sv = state[base + v]
        if sv == CLOSED or (sv == OPEN and gu + move_len[m] >= g[base + v]):
            continue
        di, dj, dk = moves[m, 0], moves[m, 1], moves[m, 2]
        pv[0] = origin[0] + (i + di) * res
        pv[1] = origin[1] + (j + dj) * res
        pv[2] = origin[2] + (k + dk) * res
        # cu >= r + length: the ball about u alone holds the move's capsule (clearance_proves_free would say so
        # too, after a division), which is most moves in open space
        if cu < move_len[m] + free_margin and not clearance_proves_free(cu, cv, move_len[m], r):
            # Moves of up to two cells per axis lie in the block of cells between their end nodes, whose lists
            # hold every obstacle they can come within r of.
            if abs(di) <= 2 and abs(dj) <= 2 and abs(dk) <= 2:
                if _block_blocked(i, j, k, di, dj, dk, pu, pv, r, cells, cell_start, cell_items, kinds, params, aabbs,
                                  scratch):  # fmt: skip
                    continue
            elif not segment_free(
                pu, pv, r, origin, res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch
            ):
                continue
        out_v[n] = v
        out_c[n] = move_len[m]
        out_p[n, 0] = pv[0]
        out_p[n, 1] = pv[1]
        out_p[n, 2] = pv[2]
        n += 1
    qs = start_index[u]
    if qs > 0:
        n = _add(n_grid, start_cost[qs - 1], gu, g, state, base, out_v, out_c, n)
    qg = goal_index[u]
    if qg > 0:
        n = _add(n_grid + 1, goal_cost[qg - 1], gu, g, state, base, out_v, out_c, n)
    return n


@njit(cache=True, nogil=True)
def link_nodes(point, lo, hi, reach_xy, tan_pitch, shape, pad, origin, res, clearance, r, cells, cell_start,
               cell_items, kinds, params, aabbs, stamps, scratch):  # fmt: skip
    """Flat ids (ascending), their ids on the grid padded by ``pad`` (``pad_clearance``) and lengths of the
    flyable segments from ``point`` to the free grid nodes of the index box ``[lo, hi]`` within ``reach_xy``
    horizontally and within the pitch limit (``search._links``)."""
    count = (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1)
    flat = np.empty(max(count, 0), dtype=np.int64)
    padded = np.empty(max(count, 0), dtype=np.int64)
    cost = np.empty(max(count, 0))
    pv = np.empty(3)
    ny, nz = shape[1], shape[2]
    py, pz = ny + 2 * pad, nz + 2 * pad
    n = 0
    for i in range(lo[0], hi[0] + 1):
        for j in range(lo[1], hi[1] + 1):
            for k in range(lo[2], hi[2] + 1):
                f = (i * ny + j) * nz + k
                pv[0] = origin[0] + i * res
                pv[1] = origin[1] + j * res
                pv[2] = origin[2] + k * res
                dx, dy, dz = pv[0] - point[0], pv[1] - point[1], pv[2] - point[2]
                horizontal = math.hypot(dx, dy)
                # written as the numpy filter was, so a nan (an infinite limit times 0) fails the same way
                ok = clearance[f] >= r - _EPS and horizontal <= reach_xy + _EPS
                if not (ok and abs(dz) <= tan_pitch * horizontal + _EPS):
                    continue
                if segment_free(point, pv, r, origin, res, cells, cell_start, cell_items, kinds, params, aabbs, stamps,
                                scratch):  # fmt: skip
                    flat[n] = f
                    padded[n] = ((i + pad) * py + j + pad) * pz + k + pad
                    cost[n] = math.sqrt(dx * dx + dy * dy + dz * dz)
                    n += 1
    return flat[:n].copy(), padded[:n].copy(), cost[:n].copy()


@njit(cache=True, nogil=True)
def trace(parent, last, first):
    """Node ids from ``first`` to ``last`` following ``parent`` links back from ``last``."""
    return trace_from(parent, 0, last, first)


@njit(cache=True, nogil=True)
def trace_from(parent, base, last, first):
    """``trace`` with node ``v``'s parent at ``parent[base + v]``."""
    count = 1
    v = last
    while v != first:
        v = parent[base + v]
        count += 1
    out = np.empty(count, dtype=np.int64)
    v = last
    for q in range(count - 1, -1, -1):
        out[q] = v
        if q > 0:
            v = parent[base + v]
    return out
