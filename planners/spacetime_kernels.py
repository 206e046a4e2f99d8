"""numba kernels of the space-time certifier (``planners.spacetime``): a static distance-to-goal field and a
weighted A* over the ``(x, y, z, t)`` lattice.

The lattice has nodes ``origin + (i, j, k) * res`` (node ``(i * ny + j) * nz + k``) and time steps of ``dt``;
a state is ``n * n_cells + node``. Each step applies one move of the move set (zero: hover). Every step is checked
conservatively over its whole duration, never only at the samples:

- static: both nodes keep ``r_safe`` and the capped node clearances prove the segment free
  (``(c_a + c_b - len) / 2 >= r_safe``: the distance field is 1-Lipschitz), else the exact capsule test of
  ``world_kernels.segment_free`` decides (cached per node and move);
- moving obstacle ``k`` (positions ``q_n``, ``q_{n+1}`` at the step's ends, at most ``V_k = v_max dt`` apart):
  with ``l(s)`` the chord between them, any true position during the step lies within
  ``sqrt(s (1 - s) (V_k^2 - |q_{n+1} - q_n|^2)) <= sqrt(V_k^2 - |dq|^2) / 2`` of ``l(s)``; the vehicle moves on
  its straight segment, so the exact closest approach to the chord, less that bound, is a lower bound of the
  true centre distance, which must be at least ``r_k + r_safe``.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.world_kernels import segment_free

__all__ = ["distance_to_goal", "spacetime_astar", "step_distance"]

FOUND = 0
NO_PATH = 1
BUDGET = 2
_UNKNOWN, _FREE, _BLOCKED = 0, 1, 2


@njit(cache=True)
def distance_to_goal(shape, clearance, r_safe, res, goal_node):
    """Dijkstra distance (m) from every node to ``goal_node`` over the 26-neighbour graph of nodes that keep
    ``r_safe`` (node clearance only: a heuristic, not a check); ``inf`` where the goal is not reachable."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    out = np.full(nx * ny * nz, math.inf)
    if clearance[goal_node] < r_safe:
        return out
    out[goal_node] = 0.0
    heap = [(0.0, np.int64(goal_node))]
    while len(heap) > 0:
        d, u = heapq.heappop(heap)
        if d > out[u]:
            continue
        i, j, k = u // (ny * nz), (u // nz) % ny, u % nz
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    a, b, c = i + di, j + dj, k + dk
                    if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                        continue
                    v = (a * ny + b) * nz + c
                    if clearance[v] < r_safe:
                        continue
                    nd = d + res * math.sqrt(di * di + dj * dj + dk * dk)
                    if nd < out[v]:
                        out[v] = nd
                        heapq.heappush(heap, (nd, np.int64(v)))
    return out


@njit(cache=True, inline="always")
def step_distance(ax, ay, az, bx, by, bz, q0, q1, n, k, max_step):
    """Lower bound of the centre distance between the vehicle (straight from a to b) and obstacle ``k`` (from
    ``q0[n, k]`` to ``q1[n, k]``, displacement at most ``max_step[k]``) over one time step."""
    rx, ry, rz = ax - q0[n, k, 0], ay - q0[n, k, 1], az - q0[n, k, 2]
    cx, cy, cz = q1[n, k, 0] - q0[n, k, 0], q1[n, k, 1] - q0[n, k, 1], q1[n, k, 2] - q0[n, k, 2]
    wx, wy, wz = (bx - ax) - cx, (by - ay) - cy, (bz - az) - cz
    ww = wx * wx + wy * wy + wz * wz
    s = 0.0
    if ww > 1e-18:
        s = min(max(-(rx * wx + ry * wy + rz * wz) / ww, 0.0), 1.0)
    dx, dy, dz = rx + s * wx, ry + s * wy, rz + s * wz
    chord2 = cx * cx + cy * cy + cz * cz
    wobble = 0.5 * math.sqrt(max(max_step[k] * max_step[k] - chord2, 0.0))
    return math.sqrt(dx * dx + dy * dy + dz * dz) - wobble


@njit(cache=True, inline="always")
def _node_xyz(node, ny, nz, origin, res):
    return (
        origin[0] + (node // (ny * nz)) * res,
        origin[1] + ((node // nz) % ny) * res,
        origin[2] + (node % nz) * res,
    )


@njit(cache=True)
def _dynamic_clear(ax, ay, az, bx, by, bz, obs, n, near, count, radius, max_step, r_safe):
    """Smallest conservative surface distance to the listed obstacles over step ``n`` (``inf`` if none)."""
    best = math.inf
    for q in range(count):
        k = near[q]
        d = step_distance(ax, ay, az, bx, by, bz, obs, obs[1:], n, k, max_step) - radius[k]
        if d < best:
            best = d
    return best


@njit(cache=True)
def _static_ok(a_node, m, b_node, ax, ay, az, bx, by, bz, move_len, clearance, r_safe, cache, geo_args):
    n_moves = move_len.shape[0]
    slot = a_node * n_moves + m
    known = cache[slot]
    if known != _UNKNOWN:
        return known == _FREE
    ok = clearance[a_node] >= r_safe and clearance[b_node] >= r_safe
    if ok and 0.5 * (clearance[a_node] + clearance[b_node] - move_len[m]) < r_safe:
        g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch, pa, pb = geo_args
        pa[0], pa[1], pa[2] = ax, ay, az
        pb[0], pb[1], pb[2] = bx, by, bz
        ok = segment_free(
            pa, pb, r_safe, g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch
        )
    cache[slot] = _FREE if ok else _BLOCKED
    return ok


@njit(cache=True)
def spacetime_astar(lattice, obstacles, geo_args, start_node, goal_pt, r_safe, horizon, weight, max_expansions):
    """Weighted A* from ``(start_node, step 0)`` to ``goal_pt`` within ``horizon`` steps.

    ``lattice = (shape, origin, res, moves, move_len, clearance, dist_goal, goal_node, max_speed_step)``,
    ``obstacles = (positions (horizon + 2, K, 3), radius (K), max_step (K))``. Returns
    ``(status, states (n_cells * step + node) from start to the goal node, expansions, final_clear)``; the path's
    last step from the goal node to ``goal_pt`` is checked and its clearance is ``final_clear``.
    """
    shape, origin, res, moves, move_len, clearance, dist_goal, goal_node, max_speed_step = lattice
    obs, radius, max_step = obstacles
    nx, ny, nz = shape[0], shape[1], shape[2]
    n_cells = nx * ny * nz
    n_moves = moves.shape[0]
    n_obs = radius.shape[0]
    longest = 0.0
    for m in range(n_moves):
        longest = max(longest, move_len[m])
    cache = np.zeros(n_cells * n_moves, dtype=np.uint8)
    near = np.empty(max(n_obs, 1), dtype=np.int64)
    parent = {np.int64(start_node): np.int64(-1)}
    start_key = np.int64(start_node)
    heap = [(weight * _h(start_node, dist_goal, origin, res, ny, nz, goal_pt, max_speed_step), 0.0, start_key)]
    expansions = 0
    while len(heap) > 0:
        _, _, key = heapq.heappop(heap)
        n = key // n_cells
        node = key % n_cells
        ax, ay, az = _node_xyz(node, ny, nz, origin, res)
        count = 0
        for k in range(n_obs):
            dx, dy, dz = ax - obs[n, k, 0], ay - obs[n, k, 1], az - obs[n, k, 2]
            reach = radius[k] + r_safe + max_step[k] + longest
            if dx * dx + dy * dy + dz * dz <= reach * reach:
                near[count] = k
                count += 1
        if node == goal_node:
            gx, gy, gz = goal_pt[0], goal_pt[1], goal_pt[2]
            clear_goal = _dynamic_clear(ax, ay, az, gx, gy, gz, obs, n, near, count, radius, max_step, r_safe)
            g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch, pa, pb = geo_args
            pa[0], pa[1], pa[2] = ax, ay, az
            pb[0], pb[1], pb[2] = gx, gy, gz
            free = segment_free(
                pa, pb, r_safe, g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch
            )
            if free and clear_goal >= r_safe:
                return FOUND, _trace(parent, key), expansions, clear_goal
        if n >= horizon:
            continue
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions, math.inf
        expansions += 1
        i, j, kk = node // (ny * nz), (node // nz) % ny, node % nz
        for m in range(n_moves):
            a, b, c = i + moves[m, 0], j + moves[m, 1], kk + moves[m, 2]
            if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                continue
            nxt = (a * ny + b) * nz + c
            key2 = np.int64((n + 1) * n_cells + nxt)
            if key2 in parent:
                continue
            bx, by, bz = origin[0] + a * res, origin[1] + b * res, origin[2] + c * res
            if not _static_ok(node, m, nxt, ax, ay, az, bx, by, bz, move_len, clearance, r_safe, cache, geo_args):
                continue
            if count and _dynamic_clear(ax, ay, az, bx, by, bz, obs, n, near, count, radius, max_step, r_safe) < r_safe:
                continue
            parent[key2] = key
            h = _h(nxt, dist_goal, origin, res, ny, nz, goal_pt, max_speed_step)
            heapq.heappush(heap, ((n + 1) + weight * h, h, key2))
    return NO_PATH, np.empty(0, dtype=np.int64), expansions, math.inf


@njit(cache=True, inline="always")
def _h(node, dist_goal, origin, res, ny, nz, goal_pt, max_speed_step):
    """Steps to go at the lattice's top speed along the static distance-to-goal (Euclidean where unreachable)."""
    d = dist_goal[node]
    if not math.isfinite(d):
        x, y, z = _node_xyz(node, ny, nz, origin, res)
        d = math.sqrt((x - goal_pt[0]) ** 2 + (y - goal_pt[1]) ** 2 + (z - goal_pt[2]) ** 2)
    return d / max_speed_step


@njit(cache=True)
def _trace(parent, key):
    out = []
    while key >= 0:
        out.append(key)
        key = parent[key]
    result = np.empty(len(out), dtype=np.int64)
    for q in range(len(out)):
        result[q] = out[len(out) - 1 - q]
    return result
