# mypy: disallow-untyped-defs=False, disallow-incomplete-defs=False, disallow-untyped-calls=False
# (numba kernels take tuples of arrays that numba types at compile time; the wrappers in turn_search are typed)
"""numba kernels of the limit-aware planning stage (``planners.turn_search``): A* over (node, incoming move)
states with a turn limit, and the turn-limited dynamic programme that prunes its path.

State graph of ``turn_search_kernel``: state ``v * M + m`` is grid node v entered by move m (``M`` moves); state
``n_grid * M + l`` is the node of start link l entered from the exact start; the last state is the exact goal.
A move m_out may follow the state's incoming direction only when the angle between them is at most
``max_turn_deg`` (the table ``turn_ok`` for moves, ``link_ok`` for start links; the goal link is tested on the
fly). Edge costs are Euclidean lengths. The heuristic is the exact cost to go of the same moves without the turn
limit (``goal_distance_kernel``, a Dijkstra from the goal over the nodes): a relaxation, so admissible and
consistent, and far tighter than the straight-line distance where the limits force long detours (measured on
the wall example of issue 11: 1.1 k expansions against 109 k). The first time the goal is popped its path is the
shortest path of the state graph: every segment within the pitch
limit (the move set), every vertex within the turn limit, every segment free (exact capsule test). Ties prefer
the smaller heuristic (deeper states), then the smaller state id: deterministic.

A move's validity depends only on its node, not on the incoming move, so it is tested once per (node, move) and
cached (``0`` unknown, ``1`` free, ``2`` blocked).
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.prune_kernel import visible
from planners.search_kernels import clearance_proves_free

__all__ = ["goal_distance_kernel", "turn_dp_kernel", "turn_search_kernel", "turn_slide_kernel"]

FOUND = 0
NO_PATH = 1
BUDGET = 2

_EPS = 1e-9


@njit(cache=True, nogil=True, inline="always")
def _node_xyz(v, shape, origin, res, out):
    ny, nz = shape[1], shape[2]
    out[0] = origin[0] + (v // (ny * nz)) * res
    out[1] = origin[1] + ((v // nz) % ny) * res
    out[2] = origin[2] + (v % nz) * res


@njit(cache=True, nogil=True, inline="always")
def _turn_within(ax, ay, az, bx, by, bz, cos_max):
    """The angle between two non-zero vectors is at most the limit whose cosine is ``cos_max``."""
    na = math.sqrt(ax * ax + ay * ay + az * az)
    nb = math.sqrt(bx * bx + by * by + bz * bz)
    if na < 1e-12 or nb < 1e-12:
        return True
    return (ax * bx + ay * by + az * bz) / (na * nb) >= cos_max - 1e-12


@njit(cache=True, nogil=True)
def _move_free(v, m, w, pu, pv, cache, clearance, move_len, r, tan_pitch, origin, res, geo):
    """The move m from node v to node w is free (cached per (node, move))."""
    key = v * move_len.shape[0] + m
    if cache[key] == 0:
        ok = clearance_proves_free(clearance[v], clearance[w], move_len[m], r) or visible(
            pu, pv, r, tan_pitch, origin, res, geo
        )
        cache[key] = 1 if ok else 2
    return cache[key] == 1


@njit(cache=True, nogil=True)
def _push(heap, g, parent, s, cost, from_state, h):
    if cost < g[s] - 1e-12:
        g[s] = cost
        parent[s] = from_state
        heapq.heappush(heap, (cost + h, h, s))


@njit(cache=True, nogil=True)
def _trace(parent, goal_state):
    count = 0
    s = parent[goal_state]
    while s >= 0:
        count += 1
        s = parent[s]
    out = np.empty(count, dtype=np.int64)
    s = parent[goal_state]
    for q in range(count - 1, -1, -1):
        out[q] = s
        s = parent[s]
    return out


@njit(cache=True, nogil=True)
def _expand(s, g, parent, closed, heap, cache, grid, links, geo, r, tan_pitch, turn_ok, link_ok, cos_max, start_pt,
            goal_pt, pu, pv, h_node):  # fmt: skip
    """Relax the successors of state s (its moves within the turn limit, and the goal link)."""
    shape, moves, move_len, origin, res, clearance = grid
    start_nodes, _, goal_link, _ = links
    n_moves = moves.shape[0]
    n_grid = clearance.shape[0]
    n_states = n_grid * n_moves
    goal_state = n_states + start_nodes.shape[0]
    if s < n_states:
        v, m_in = s // n_moves, s % n_moves
        _node_xyz(v, shape, origin, res, pu)
        dx, dy, dz = float(moves[m_in, 0]), float(moves[m_in, 1]), float(moves[m_in, 2])
        row = turn_ok[m_in]
    else:
        v = start_nodes[s - n_states]
        _node_xyz(v, shape, origin, res, pu)
        dx, dy, dz = pu[0] - start_pt[0], pu[1] - start_pt[1], pu[2] - start_pt[2]
        row = link_ok[s - n_states]
    nx, ny, nz = shape[0], shape[1], shape[2]
    i, j, k = v // (ny * nz), (v // nz) % ny, v % nz
    for m in range(n_moves):
        if row[m] == 0:
            continue
        ii, jj, kk = i + moves[m, 0], j + moves[m, 1], k + moves[m, 2]
        if ii < 0 or jj < 0 or kk < 0 or ii >= nx or jj >= ny or kk >= nz:
            continue
        w = (ii * ny + jj) * nz + kk
        t = w * n_moves + m
        cost = g[s] + move_len[m]
        if closed[t] != 0 or h_node[w] == math.inf or cost >= g[t] - 1e-12:
            continue
        _node_xyz(w, shape, origin, res, pv)
        if not _move_free(v, m, w, pu, pv, cache, clearance, move_len, r, tan_pitch, origin, res, geo):
            continue
        _push(heap, g, parent, t, cost, s, h_node[w])
    if goal_link[v] < math.inf and _turn_within(
        dx, dy, dz, goal_pt[0] - pu[0], goal_pt[1] - pu[1], goal_pt[2] - pu[2], cos_max
    ):
        _push(heap, g, parent, goal_state, g[s] + goal_link[v], s, 0.0)


@njit(cache=True, nogil=True)
def turn_search_kernel(grid, links, geo, r, tan_pitch, turn_ok, link_ok, cos_max, start_pt, goal_pt, max_expansions,
                       h_node):  # fmt: skip
    """Return ``(status, states on the path, expansions)``; the state list excludes the exact start and goal
    (empty for the direct segment). Status FOUND, NO_PATH or BUDGET."""
    _, moves, _, _, _, clearance = grid
    start_nodes, start_cost, _, direct_cost = links
    n_moves = moves.shape[0]
    n_states = clearance.shape[0] * n_moves
    goal_state = n_states + start_nodes.shape[0]
    g = np.full(goal_state + 1, math.inf)
    parent = np.full(goal_state + 1, -1, dtype=np.int32)
    closed = np.zeros(goal_state + 1, dtype=np.uint8)
    cache = np.zeros(n_states, dtype=np.uint8)
    pu = np.empty(3)
    pv = np.empty(3)
    heap = [(math.inf, 0.0, np.int64(0))]
    heapq.heappop(heap)
    for q in range(start_nodes.shape[0]):
        if h_node[start_nodes[q]] < math.inf:
            _push(heap, g, parent, n_states + q, start_cost[q], -1, h_node[start_nodes[q]])
    if direct_cost < math.inf:
        _push(heap, g, parent, goal_state, direct_cost, -1, 0.0)
    expansions = 0
    while len(heap) > 0:
        _, _, s = heapq.heappop(heap)
        if closed[s] != 0:
            continue
        if s == goal_state:
            return FOUND, _trace(parent, goal_state), expansions
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions
        closed[s] = 1
        expansions += 1
        _expand(s, g, parent, closed, heap, cache, grid, links, geo, r, tan_pitch, turn_ok, link_ok, cos_max,
                start_pt, goal_pt, pu, pv, h_node)  # fmt: skip
    return NO_PATH, np.empty(0, dtype=np.int64), expansions


@njit(cache=True, nogil=True)
def goal_distance_kernel(grid, goal_link, geo, r, tan_pitch):
    """Shortest distance (m) from every grid node to the exact goal over the moves and the goal links, without
    the turn limit (``inf`` where the goal is out of reach). The move set is symmetric and a move's validity does
    not depend on its direction, so a Dijkstra from the goal over the same moves gives it."""
    shape, moves, move_len, origin, res, clearance = grid
    n_grid = clearance.shape[0]
    nx, ny, nz = shape[0], shape[1], shape[2]
    dist = goal_link.copy()
    done = np.zeros(n_grid, dtype=np.uint8)
    pu = np.empty(3)
    pv = np.empty(3)
    heap = [(math.inf, np.int64(0))]
    heapq.heappop(heap)
    for linked in range(n_grid):
        if dist[linked] < math.inf:
            heapq.heappush(heap, (dist[linked], np.int64(linked)))
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if done[v] != 0:
            continue
        done[v] = 1
        _node_xyz(v, shape, origin, res, pu)
        i, j, k = v // (ny * nz), (v // nz) % ny, v % nz
        for m in range(moves.shape[0]):
            ii, jj, kk = i + moves[m, 0], j + moves[m, 1], k + moves[m, 2]
            if ii < 0 or jj < 0 or kk < 0 or ii >= nx or jj >= ny or kk >= nz:
                continue
            w = (ii * ny + jj) * nz + kk
            if done[w] != 0 or clearance[w] < r - _EPS or d + move_len[m] >= dist[w]:
                continue
            _node_xyz(w, shape, origin, res, pv)
            if clearance_proves_free(clearance[v], clearance[w], move_len[m], r) or visible(
                pu, pv, r, tan_pitch, origin, res, geo
            ):
                dist[w] = d + move_len[m]
                heapq.heappush(heap, (dist[w], np.int64(w)))
    return dist


@njit(cache=True, nogil=True, inline="always")
def _seg_len(points, i, j):
    return math.sqrt(
        (points[j, 0] - points[i, 0]) ** 2 + (points[j, 1] - points[i, 1]) ** 2 + (points[j, 2] - points[i, 2]) ** 2
    )


@njit(cache=True, nogil=True)
def _corner_ok(points, i, j, k, cos_max):
    return _turn_within(
        points[j, 0] - points[i, 0], points[j, 1] - points[i, 1], points[j, 2] - points[i, 2],
        points[k, 0] - points[j, 0], points[k, 1] - points[j, 1], points[k, 2] - points[j, 2], cos_max,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def _seen(vis, points, i, j, r, tan_pitch, origin, res, geo):
    """Visibility of the candidate pair (i, j), tested once; consecutive candidates are the input's own legs."""
    if j == i + 1:
        return True
    if vis[i, j] == 0:
        vis[i, j] = 1 if visible(points[i], points[j], r, tan_pitch, origin, res, geo) else 2
    return vis[i, j] == 1


@njit(cache=True, nogil=True)
def _better(segs_a, len_a, segs_b, len_b, by_segments):
    if by_segments:
        return segs_a < segs_b or (segs_a == segs_b and len_a < len_b - 1e-12)
    return len_a < len_b - 1e-12


@njit(cache=True, nogil=True)
def _turn_dp(points, vis, r, tan_pitch, origin, res, geo, cos_max, by_segments):
    """Best sub-polyline over states (i, j) = "last segment i -> j", every corner within the turn limit.

    ``by_segments``: fewest segments, then shortest; else shortest. Returns the kept indices."""
    n = points.shape[0]
    length = np.full((n, n), math.inf)
    segs = np.full((n, n), 1 << 30, dtype=np.int64)
    prev = np.full((n, n), -1, dtype=np.int64)
    for j in range(1, n):
        if _seen(vis, points, 0, j, r, tan_pitch, origin, res, geo):
            length[0, j] = _seg_len(points, 0, j)
            segs[0, j] = 1
    for j in range(1, n - 1):
        for i in range(j):
            if length[i, j] == math.inf:
                continue
            for k in range(j + 1, n):
                cand_len = length[i, j] + _seg_len(points, j, k)
                if not _better(segs[i, j] + 1, cand_len, segs[j, k], length[j, k], by_segments):
                    continue
                if not _corner_ok(points, i, j, k, cos_max):
                    continue
                if not _seen(vis, points, j, k, r, tan_pitch, origin, res, geo):
                    continue
                length[j, k] = cand_len
                segs[j, k] = segs[i, j] + 1
                prev[j, k] = i
    best = -1
    for i in range(n - 1):
        if length[i, n - 1] < math.inf and (
            best < 0 or _better(segs[i, n - 1], length[i, n - 1], segs[best, n - 1], length[best, n - 1], by_segments)
        ):
            best = i
    if best < 0:
        return np.arange(n)
    out = np.empty(segs[best, n - 1] + 1, dtype=np.int64)
    j, i = n - 1, best
    q = out.shape[0] - 1
    while i >= 0:
        out[q] = j
        q -= 1
        j, i = i, prev[i, j]
    out[0] = j
    return out


@njit(cache=True, nogil=True)
def turn_dp_kernel(points, r, tan_pitch, origin, res, geo, cos_max, length_slack):
    """Indices of the flyable sub-polyline whose every corner turns by at most the limit: the fewest segments
    when that path is at most ``1 + length_slack`` times as long as the shortest such path, else the shortest.

    The input polyline must itself respect the turn limit (then it is a feasible answer, so one always exists).
    """
    n = points.shape[0]
    vis = np.zeros((n, n), dtype=np.uint8)
    shortest = _turn_dp(points, vis, r, tan_pitch, origin, res, geo, cos_max, False)
    fewest = _turn_dp(points, vis, r, tan_pitch, origin, res, geo, cos_max, True)
    total_s = 0.0
    for q in range(shortest.shape[0] - 1):
        total_s += _seg_len(points, shortest[q], shortest[q + 1])
    total_f = 0.0
    for q in range(fewest.shape[0] - 1):
        total_f += _seg_len(points, fewest[q], fewest[q + 1])
    return fewest if total_f <= total_s * (1.0 + length_slack) + 1e-9 else shortest


@njit(cache=True, nogil=True)
def _corner_ok_at(points, i, u, cos_max):
    """The corners at i - 1, i and i + 1 stay within the limit when vertex i moves to ``u``."""
    n = points.shape[0]
    for c in range(max(i - 1, 1), min(i + 2, n - 1)):
        a = u if c - 1 == i else points[c - 1]
        b = u if c == i else points[c]
        d = u if c + 1 == i else points[c + 1]
        if not _turn_within(b[0] - a[0], b[1] - a[1], b[2] - a[2], d[0] - b[0], d[1] - b[1], d[2] - b[2], cos_max):
            return False
    return True


@njit(cache=True, nogil=True)
def _slide_one(points, i, target, r, tan_pitch, origin, res, geo, cos_max, iterations):
    """Move vertex i towards ``target`` by the largest bisected fraction that keeps its two segments flyable and
    the three corners around it within the turn limit; return the distance moved."""
    v = points[i].copy()
    lo, hi = 0.0, 1.0
    u = np.empty(3)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        u[:] = v + mid * (target - v)
        if (
            _corner_ok_at(points, i, u, cos_max)
            and visible(points[i - 1], u, r, tan_pitch, origin, res, geo)
            and visible(u, points[i + 1], r, tan_pitch, origin, res, geo)
        ):
            lo = mid
        else:
            hi = mid
    if lo == 0.0:
        return 0.0
    points[i] = v + lo * (target - v)
    return lo * math.sqrt(np.sum((target - v) ** 2))


@njit(cache=True, nogil=True)
def turn_slide_kernel(points, r, tan_pitch, origin, res, geo, cos_max, passes, iterations):
    """``prune_kernel.slide_kernel`` with the turn limit: each interior vertex moves towards the chord of its
    neighbours, then along each leg, only as far as every segment stays flyable and every corner within the
    limit. The sum of the distances to the neighbours is convex, so no move lengthens the path."""
    n = points.shape[0]
    for _ in range(passes):
        moved = 0.0
        for i in range(1, n - 1):
            a, b = points[i - 1], points[i + 1]
            d = b - a
            dd = np.sum(d * d)
            t = 0.0 if dd == 0.0 else min(max(np.sum((points[i] - a) * d) / dd, 0.0), 1.0)
            moved += _slide_one(points, i, a + t * d, r, tan_pitch, origin, res, geo, cos_max, iterations)
            moved += _slide_one(points, i, points[i - 1].copy(), r, tan_pitch, origin, res, geo, cos_max, iterations)
            moved += _slide_one(points, i, points[i + 1].copy(), r, tan_pitch, origin, res, geo, cos_max, iterations)
        if moved < 1e-3:
            break
    return points
