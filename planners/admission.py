"""Admission of a scenario to planning: the size of the lattice it asks for, and the obstacles a kernel may see.

``load_scenario`` already bounds every coordinate and size (``MAX_COORD_M``, ``MIN_RESOLUTION_M``); what is
left depends on the planner's settings, so it is checked here, by ``planners.plan`` and by the service before it
queues a plan, with the same code and the same messages:

- the lattice ``plan`` would build at the scenario's resolution: its node count and an estimate of the memory
  it takes (node arrays of the world and the search, and the broad-phase lists of the obstacles, each listed in
  every cell its grown box touches) against ``LatticeLimits``;
- the obstacles the kernels see: those wholly outside the bounds grown by a margin are dropped and boxes that
  stick out are clipped to it (``clip_obstacles``), so no kernel ever meets a coordinate far from the lattice.

Every refusal is a ``ValueError`` that starts with the field and says how big the request was and the limit.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planners.geometry import BOX, pack_obstacles
from planners.scenario import MAX_COORD_M, MIN_RESOLUTION_M, Box, Cylinder, Obstacle, Scenario, Sphere

__all__ = [
    "BYTES_PER_NODE",
    "MAX_COORD_M",
    "MIN_RESOLUTION_M",
    "LatticeLimits",
    "LatticeSize",
    "admit",
    "clip_margin_m",
    "clip_obstacles",
    "clip_packed",
    "lattice_shape",
    "lattice_size",
    "packed_clipped",
]

Vec3Array = npt.NDArray[np.float64]

BYTES_PER_NODE = 110
"""Memory of one lattice node in the world and a search: the clearance field (8 bytes), the link costs (16), the
g-values, parents and closed flags of both sides of a bidirectional search (34), the broad-phase cell offsets (8)
and the heaps. Measured: peak RSS grew by 89 bytes per node for a plain A* that expanded every node of a
160 x 160 x 80 lattice (2.0e6 nodes, 174 MB); the bidirectional search's second side adds 17."""

BYTES_PER_ITEM = 4
"""One broad-phase list entry (int32 obstacle index)."""


@dataclass(frozen=True, kw_only=True)
class LatticeLimits:
    """How large a planning lattice may be.

    Attributes
    ----------
    max_nodes
        Nodes of the lattice at the scenario's resolution (nx * ny * nz).
    max_bytes
        Estimated memory of the world model and the search on that lattice (``BYTES_PER_NODE`` per node plus
        ``BYTES_PER_ITEM`` per broad-phase entry).
    """

    max_nodes: int = 20_000_000
    max_bytes: int = 3 * 1024**3

    def __post_init__(self) -> None:
        for name in ("max_nodes", "max_bytes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class LatticeSize:
    """The lattice a resolution and node offset give, and its estimated cost."""

    shape: tuple[int, int, int]
    nodes: int
    items: int
    bytes: int

    def describe(self) -> str:
        nx, ny, nz = self.shape
        return f"lattice {nx}x{ny}x{nz} = {_count(self.nodes)} nodes ({_bytes(self.bytes)})"


def _count(n: int) -> str:
    return str(n) if n < 1_000_000 else f"{float(n):.1e}"


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n:.0f} B"


def lattice_shape(
    low: npt.NDArray[np.float64], high: npt.NDArray[np.float64], resolution_m: float, node_offset: float
) -> npt.NDArray[np.int64]:
    """Nodes per axis of the lattice with nodes at ``low + (index + node_offset) * resolution_m`` inside the
    bounds (at least one per axis). The one definition ``build_world`` uses too."""
    extent = (high - (low + node_offset * resolution_m)) / resolution_m
    return np.asarray(np.maximum(np.floor(extent + 1e-9) + 1, 1), dtype=np.int64)


def clip_margin_m(scenario: Scenario, resolution_m: float) -> float:
    """How far beyond the bounds obstacles are kept: every distance the kernels use (up to r_safe plus the
    clearance field's cap of under two cells) is the same for the clipped obstacles as for the true ones."""
    return scenario.vehicle.r_safe_m + 2.0 * resolution_m + 1.0


def clip_obstacles(obstacles: tuple[Obstacle, ...], low: Vec3Array, high: Vec3Array) -> tuple[Obstacle, ...]:
    """The obstacles that touch the box ``[low, high]``, boxes clipped to it (others kept whole: their size is
    bounded by ``MAX_COORD_M`` already). Distances from points inside the box shorter than the box's margin to
    the original obstacles are unchanged."""
    kept: list[Obstacle] = []
    lo = [float(v) for v in low]
    hi = [float(v) for v in high]
    for o in obstacles:
        a, b = _aabb(o)
        if any(b[k] < lo[k] or a[k] > hi[k] for k in range(3)):
            continue
        if isinstance(o, Box):
            cmin = tuple(max(o.min_enu_m[k], lo[k]) for k in range(3))
            cmax = tuple(min(o.max_enu_m[k], hi[k]) for k in range(3))
            o = Box(min_enu_m=(cmin[0], cmin[1], cmin[2]), max_enu_m=(cmax[0], cmax[1], cmax[2]))
        kept.append(o)
    return tuple(kept)


def _aabb(o: Obstacle) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if isinstance(o, Box):
        return o.min_enu_m, o.max_enu_m
    if isinstance(o, Cylinder):
        (cx, cy), r = o.center_en_m, o.radius_m
        return (cx - r, cy - r, o.z_min_m), (cx + r, cy + r, o.z_max_m)
    sphere: Sphere = o
    (x, y, z), r = sphere.center_enu_m, sphere.radius_m
    return (x - r, y - r, z - r), (x + r, y + r, z + r)


def clip_packed(
    kinds: npt.NDArray[np.int64],
    params: npt.NDArray[np.float64],
    aabbs: npt.NDArray[np.float64],
    low: Vec3Array,
    high: Vec3Array,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``clip_obstacles`` on packed arrays (``geometry.pack_obstacles``), in whole-array numpy: the same arrays
    as packing the clipped obstacles (the Python loop over 500 boxes cost 1.9 ms per call, twice per plan)."""
    lo = np.asarray(low, dtype=np.float64)
    hi = np.asarray(high, dtype=np.float64)
    keep = ~np.any((aabbs[:, 3:] < lo) | (aabbs[:, :3] > hi), axis=1)
    k, p, a = kinds[keep], params[keep], aabbs[keep]
    box = k == BOX
    if np.any(box):
        clipped = np.concatenate([np.maximum(p[box, :3], lo), np.minimum(p[box, 3:], hi)], axis=1)
        p[box] = clipped
        a[box] = clipped
    return k, p, a


_PACKED: dict[int, tuple[tuple[Obstacle, ...], tuple[npt.NDArray[Any], ...]]] = {}
_PACKED_LOCK = threading.Lock()
_PACKED_SIZE = 8
_CLIPPED: dict[tuple[Any, ...], tuple[tuple[Obstacle, ...], tuple[npt.NDArray[Any], ...]]] = {}


def _packed(obstacles: tuple[Obstacle, ...]) -> tuple[npt.NDArray[Any], ...]:
    """``pack_obstacles(obstacles)``, kept for the last few obstacle tuples (by identity; the entry holds the tuple,
    so its id is not reused while cached): a plan packs its scenario's obstacles for the admission and for every
    lattice. The arrays are never handed out, only copies of them (``clip_packed`` indexes)."""
    key = id(obstacles)
    with _PACKED_LOCK:
        hit = _PACKED.get(key)
        if hit is not None and hit[0] is obstacles:
            return hit[1]
    packed = pack_obstacles(obstacles)
    with _PACKED_LOCK:
        if len(_PACKED) >= _PACKED_SIZE:
            _PACKED.pop(next(iter(_PACKED)))
        _PACKED[key] = (obstacles, packed)
    return packed


def packed_clipped(
    scenario: Scenario, resolution_m: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The packed obstacles the kernels see at ``resolution_m``: clipped to the bounds grown by
    ``clip_margin_m`` (fresh arrays, the caller's to keep)."""
    margin = clip_margin_m(scenario, resolution_m)
    low = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64) - margin
    high = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64) + margin
    # the admission and the world of one lattice clip the same obstacles to the same box: the second gets copies
    # of the first's arrays (clip_packed is whole-array numpy, 0.1-0.3 ms on the paper maps)
    key = (id(scenario.obstacles), tuple(low.tolist()), tuple(high.tolist()))
    with _PACKED_LOCK:
        hit = _CLIPPED.get(key)
    if hit is not None and hit[0] is scenario.obstacles:
        return hit[1][0].copy(), hit[1][1].copy(), hit[1][2].copy()
    kinds, params, aabbs = _packed(scenario.obstacles)
    clipped = clip_packed(kinds, params, aabbs, low, high)
    with _PACKED_LOCK:
        if len(_CLIPPED) >= _PACKED_SIZE:
            _CLIPPED.pop(next(iter(_CLIPPED)))
        _CLIPPED[key] = (scenario.obstacles, tuple(a.copy() for a in clipped))
    return clipped


_SIZES: dict[tuple[int, float, float], tuple[Scenario, LatticeSize]] = {}
_SIZES_LOCK = threading.Lock()
_SIZES_SIZE = 64


def lattice_size(scenario: Scenario, resolution_m: float | None = None, node_offset: float = 0.5) -> LatticeSize:
    """Node count and estimated memory of the lattice ``build_world`` would build (no arrays allocated beyond
    one row per obstacle). Kept for the last scenarios asked about (by identity, as ``_packed``; a scenario is
    frozen): every plan admits its scenario before its clock starts, 0.1-0.3 ms on the paper maps each time."""
    res = scenario.resolution_m if resolution_m is None else resolution_m
    key = (id(scenario), float(res), float(node_offset))
    with _SIZES_LOCK:
        hit = _SIZES.get(key)
        if hit is not None and hit[0] is scenario:
            return hit[1]
    size = _lattice_size(scenario, res, node_offset)
    with _SIZES_LOCK:
        if len(_SIZES) >= _SIZES_SIZE:
            _SIZES.pop(next(iter(_SIZES)))
        _SIZES[key] = (scenario, size)
    return size


def _lattice_size(scenario: Scenario, res: float, node_offset: float) -> LatticeSize:
    low = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
    high = np.asarray(scenario.bounds.max_enu_m, dtype=np.float64)
    shape = lattice_shape(low, high, res, node_offset)
    nodes = math.prod(int(n) for n in shape)
    items = _broadphase_items(scenario, res, node_offset, shape)
    return LatticeSize(
        shape=(int(shape[0]), int(shape[1]), int(shape[2])),
        nodes=nodes,
        items=items,
        bytes=nodes * BYTES_PER_NODE + items * BYTES_PER_ITEM,
    )


def _broadphase_items(scenario: Scenario, res: float, node_offset: float, shape: npt.NDArray[np.int64]) -> int:
    """Entries of the broad-phase lists: each obstacle in every cell its box grown by r_safe touches (the same
    clamped ranges as ``world_kernels.build_broadphase``, counted in floating point so nothing overflows)."""
    low = np.asarray(scenario.bounds.min_enu_m, dtype=np.float64)
    _, _, aabbs = packed_clipped(scenario, res)
    if aabbs.shape[0] == 0:
        return 0
    origin = low + node_offset * res
    cells = np.maximum(shape - 1, 1).astype(np.float64)
    grow = scenario.vehicle.r_safe_m + 1e-6
    lo = np.clip(np.floor((aabbs[:, :3] - grow - origin) / res), 0.0, cells - 1)
    hi = np.clip(np.floor((aabbs[:, 3:] + grow - origin) / res), 0.0, cells - 1)
    return int(np.sum(np.prod(hi - lo + 1.0, axis=1)))


def admit(
    scenario: Scenario, limits: LatticeLimits, resolution_m: float | None = None, node_offset: float = 0.5
) -> LatticeSize:
    """The lattice's size, or ``ValueError`` naming ``resolution_m`` when it exceeds ``limits``."""
    size = lattice_size(scenario, resolution_m, node_offset)
    if size.nodes > limits.max_nodes:
        raise ValueError(
            f"resolution_m: {size.describe()} exceeds the limit of {_count(limits.max_nodes)} nodes "
            f"(max_lattice_nodes); coarsen resolution_m or shrink the bounds"
        )
    if size.bytes > limits.max_bytes:
        raise ValueError(
            f"resolution_m: lattice {'x'.join(str(n) for n in size.shape)} = {_count(size.nodes)} nodes with "
            f"{_count(size.items)} broad-phase entries needs about {_bytes(size.bytes)}, over the limit of "
            f"{_bytes(limits.max_bytes)} (max_lattice_bytes); coarsen resolution_m, shrink the bounds or the obstacles"
        )
    return size
