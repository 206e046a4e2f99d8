"""numba kernels of the space-time certifier (``planners.spacetime``): a static distance-to-goal field and a
weighted A* over ``(node, velocity, time step)`` states.

The lattice has nodes ``origin + (i, j, k) * res`` (node ``(i * ny + j) * nz + k``) and time steps of ``dt``; a
velocity is an integer vector of cells per step; a state is ``(n * n_vel + w) * n_cells + node``. Each step
moves by its velocity, chosen among the successors of the previous step's velocity (the limits: see
``planners.spacetime``). Every step is checked conservatively over its whole duration, never only at samples, as
two half steps through its midpoint:

- static: both nodes keep ``r_need`` and the capped node clearances prove the segment free
  (``(c_a + c_b - len) / 2 >= r_need``: the distance field is 1-Lipschitz), else the exact capsule test of
  ``world_kernels.segment_free`` decides (cached per node and velocity);
- moving obstacle ``k`` (positions ``q_n``, ``q_{n+1}`` at a half step's ends, at most ``V_k = v_max dt / 2``
  apart): with ``l(s)`` the chord between them, any true position during the half step lies within
  ``sqrt(s (1 - s) (V_k^2 - |q_{n+1} - q_n|^2)) <= sqrt(V_k^2 - |dq|^2) / 2`` of ``l(s)``; the vehicle moves on
  its straight segment, so the exact closest approach to the chord, less that bound, is a lower bound of the
  true centre distance, which must be at least ``r_k + r_need``.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from planners.world_kernels import segment_free

__all__ = ["distance_to_goal", "kinodynamic_astar", "step_distance"]

FOUND = 0
NO_PATH = 1
BUDGET = 2
_UNKNOWN, _FREE, _BLOCKED = 0, 1, 2


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True, inline="always")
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


@njit(cache=True, nogil=True, inline="always")
def _node_xyz(node, ny, nz, origin, res):
    return (
        origin[0] + (node // (ny * nz)) * res,
        origin[1] + ((node // nz) % ny) * res,
        origin[2] + (node % nz) * res,
    )


@njit(cache=True, nogil=True)
def _dynamic_clear(ax, ay, az, bx, by, bz, obs, n, near, count, radius, max_step, r_safe):
    """Smallest conservative surface distance to the listed obstacles over step ``n`` (``inf`` if none)."""
    best = math.inf
    for q in range(count):
        k = near[q]
        d = step_distance(ax, ay, az, bx, by, bz, obs, obs[1:], n, k, max_step) - radius[k]
        if d < best:
            best = d
    return best


@njit(cache=True, nogil=True, inline="always")
def _h(node, dist_goal, origin, res, ny, nz, goal_pt, max_speed_step):
    """Steps to go at the lattice's top speed along the static distance-to-goal (Euclidean where unreachable)."""
    d = dist_goal[node]
    if not math.isfinite(d):
        x, y, z = _node_xyz(node, ny, nz, origin, res)
        d = math.sqrt((x - goal_pt[0]) ** 2 + (y - goal_pt[1]) ** 2 + (z - goal_pt[2]) ** 2)
    return d / max_speed_step


@njit(cache=True, nogil=True)
def _trace(parent, key):
    out = []
    while key >= 0:
        out.append(key)
        key = parent[key]
    result = np.empty(len(out), dtype=np.int64)
    for q in range(len(out)):
        result[q] = out[len(out) - 1 - q]
    return result


@njit(cache=True, nogil=True)
def _capsule(ax, ay, az, bx, by, bz, r, geo_args):
    g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch, pa, pb = geo_args
    pa[0], pa[1], pa[2] = ax, ay, az
    pb[0], pb[1], pb[2] = bx, by, bz
    return segment_free(
        pa, pb, r, g_origin, g_res, cells, cell_start, cell_items, kinds, params, aabbs, stamps, scratch
    )


@njit(cache=True, nogil=True)
def _static_move_ok(a_node, w, b_node, ax, ay, az, bx, by, bz, length, clearance, r_first, r_need, cache, n_vel,
                    geo_args):  # fmt: skip
    """Is the segment a -> b (velocity ``w`` from node ``a_node``) clear: its first half by ``r_first`` (``r_safe``
    after a rest, where the smoothed trajectory stays on the segment), its second half by ``r_need``? Cached per
    (node, w, first half's radius)."""
    slot = (np.int64(a_node) * n_vel + w) * 2 + (1 if r_first < r_need else 0)
    known = cache.get(slot, np.uint8(_UNKNOWN))
    if known != _UNKNOWN:
        return known == _FREE
    ok = clearance[a_node] >= r_first and clearance[b_node] >= r_need
    if ok and 0.5 * (clearance[a_node] + clearance[b_node] - length) < r_need:
        mx, my, mz = 0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)
        ok = _capsule(ax, ay, az, mx, my, mz, r_first, geo_args) and _capsule(mx, my, mz, bx, by, bz, r_need, geo_args)
    cache[slot] = np.uint8(_FREE) if ok else np.uint8(_BLOCKED)
    return ok


@njit(cache=True, nogil=True)
def kinodynamic_astar(lattice, velocities, obstacles, geo_args, start_node, goal_pt, r_safe, r_need, horizon,
                      weight, max_expansions):  # fmt: skip
    """Weighted A* over states ``(step n, velocity w, node)``: one step of ``dt`` moves by the velocity's cells,
    and a step's velocity is one of the successors of the previous one (``succ``: within the acceleration and
    course-rate limits, see ``planners.spacetime``). Starts at rest at ``start_node``; ends at rest on
    ``goal_node``, then one step to ``goal_pt`` and a hover there.

    ``lattice = (shape, origin, res, clearance, dist_goal, goal_node, top_step_m)``, ``velocities = (vels (V, 3)
    cells per step, vel_len (V) metres per step, succ (V, S) -1 padded, zero)``, ``obstacles = (positions
    (2 horizon + 5, K, 3) every half step from the departure, radius (K), max_sub (K) reach per half step)``.
    Node ``n`` of the path is at half-step sample ``2 n + 1``; each step is checked as two half steps through
    its midpoint, against the movers by ``r_need`` (``r_safe`` plus the smoothing's deviation), statically by
    ``r_need`` too except next to a rest (there the smoothed trajectory stays on the segment: ``r_safe``).
    Returns ``(status, state keys from the start to the goal node, expansions, final_clear)``.
    """
    shape, origin, res, clearance, dist_goal, goal_node, top_step_m = lattice
    vels, vel_len, succ, zero = velocities
    obs, radius, max_sub = obstacles
    nx, ny, nz = shape[0], shape[1], shape[2]
    n_cells = np.int64(nx * ny * nz)
    n_vel = np.int64(vels.shape[0])
    n_succ = succ.shape[1]
    n_obs = radius.shape[0]
    longest = 0.0
    for w in range(vels.shape[0]):
        longest = max(longest, vel_len[w])
    cache = {np.int64(-1): np.uint8(0)}
    near = np.empty(max(n_obs, 1), dtype=np.int64)
    start_key = (np.int64(zero)) * n_cells + np.int64(start_node)
    parent = {start_key: np.int64(-1)}
    heap = [(weight * _h(start_node, dist_goal, origin, res, ny, nz, goal_pt, top_step_m), 0.0, start_key)]
    expansions = 0
    while len(heap) > 0:
        _, _, key = heapq.heappop(heap)
        node = key % n_cells
        rest = key // n_cells
        vi = rest % n_vel
        n = rest // n_vel
        ax, ay, az = _node_xyz(node, ny, nz, origin, res)
        j = 2 * n + 1
        count = 0
        for k in range(n_obs):
            dx, dy, dz = ax - obs[j, k, 0], ay - obs[j, k, 1], az - obs[j, k, 2]
            reach = radius[k] + r_need + 3.0 * max_sub[k] + longest + 0.1
            if dx * dx + dy * dy + dz * dz <= reach * reach:
                near[count] = k
                count += 1
        if node == goal_node and vi == zero:
            gx, gy, gz = goal_pt[0], goal_pt[1], goal_pt[2]
            mx, my, mz = 0.5 * (ax + gx), 0.5 * (ay + gy), 0.5 * (az + gz)
            clear_goal = min(
                _dynamic_clear(ax, ay, az, mx, my, mz, obs, j, near, count, radius, max_sub, r_need),
                _dynamic_clear(mx, my, mz, gx, gy, gz, obs, j + 1, near, count, radius, max_sub, r_need),
                _dynamic_clear(gx, gy, gz, gx, gy, gz, obs, j + 2, near, count, radius, max_sub, r_need),
            )
            # from rest to rest: the smoothed trajectory stays on the segment (r_safe suffices statically)
            if clear_goal >= r_need and _capsule(ax, ay, az, gx, gy, gz, r_safe, geo_args):
                return FOUND, _trace(parent, key), expansions, clear_goal
        if n >= horizon:
            continue
        if expansions >= max_expansions:
            return BUDGET, np.empty(0, dtype=np.int64), expansions, math.inf
        expansions += 1
        i, jj, kk = node // (ny * nz), (node // nz) % ny, node % nz
        for q in range(n_succ):
            w = succ[vi, q]
            if w < 0:
                break
            a, b, c = i + vels[w, 0], jj + vels[w, 1], kk + vels[w, 2]
            if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                continue
            nxt = (a * ny + b) * nz + c
            key2 = ((n + 1) * n_vel + w) * n_cells + nxt
            if key2 in parent:
                continue
            bx, by, bz = origin[0] + a * res, origin[1] + b * res, origin[2] + c * res
            r_first = r_safe if vi == zero else r_need
            if vel_len[w] > 0.0 and not _static_move_ok(
                node, w, nxt, ax, ay, az, bx, by, bz, vel_len[w], clearance, r_first, r_need, cache, n_vel, geo_args
            ):
                continue
            if count:
                mx, my, mz = 0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)
                if _dynamic_clear(ax, ay, az, mx, my, mz, obs, j, near, count, radius, max_sub, r_need) < r_need:
                    continue
                if _dynamic_clear(mx, my, mz, bx, by, bz, obs, j + 1, near, count, radius, max_sub, r_need) < r_need:
                    continue
            parent[key2] = key
            h = _h(nxt, dist_goal, origin, res, ny, nz, goal_pt, top_step_m)
            heapq.heappush(heap, ((n + 1) + weight * h, h, key2))
    return NO_PATH, np.empty(0, dtype=np.int64), expansions, math.inf
