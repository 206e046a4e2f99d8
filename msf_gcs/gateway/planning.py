"""Planning the legs of a sparse mission on an executor, and the exact check of the dense mission before upload.

Every leg is one ``planners.plan`` call (``dataclasses.replace(scenario, start, goal)``), submitted to a
``concurrent.futures.Executor`` (a process pool in the service: the numba kernels hold the GIL) and awaited
together. The legs are planned with the safety margin widened by ``quantisation_m`` (1 cm by default): the
vehicle stores positions in degE7 (1.1 cm north, 0.75 cm east here), and rounding moves a point by at most
0.7 cm, so a path planned exactly at r_safe could end that much inside it. After rounding, :func:`verify_dense`
moves a planned point by one degE7 unit where a leg still ended inside r_safe (a leg planned at the true margin
because the widened ones found nothing), then checks every leg of the dense mission with the exact segment
distances at the true r_safe, the take-off and landing columns, and the turn at each sparse waypoint (the
vehicle's ``max_turn_deg``); nothing goes to the vehicle unless all hold.
"""

from __future__ import annotations

import asyncio
import itertools
import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pymap3d

from msf_gcs.gateway.legs import (
    GROUND_M,
    NAV_LAND,
    NAV_RTL,
    NAV_TAKEOFF,
    DenseMission,
    Leg,
    item_enu_m,
)
from planners import Home, PlanStatus, Scenario, plan
from planners.geometry import point_distance
from planners.world import CollisionChecker
from vehicle_link import MissionItem

__all__ = ["LegPlan", "clearance_rounder", "flight_segments", "plan_leg", "plan_legs", "verify_dense", "warm_up"]


@dataclass(frozen=True)
class LegPlan:
    """A planned leg: ``status`` is a ``PlanStatus`` value; ``path_enu_m`` is empty unless it is ``exact``."""

    status: str
    path_enu_m: npt.NDArray[np.float64]
    length_m: float
    attempt: int = 0


def plan_leg(
    scenario: Scenario,
    start_enu_m: tuple[float, float, float],
    goal_enu_m: tuple[float, float, float],
    planner: str,
    params: dict[str, Any] | None = None,
) -> LegPlan:
    """Plan one leg (runs in an executor worker: module-level, picklable arguments and result)."""
    result = plan(replace(scenario, start_enu_m=start_enu_m, goal_enu_m=goal_enu_m), planner, **(params or {}))
    length = result.metrics.length_m if result.metrics is not None else math.nan
    return LegPlan(status=result.status.value, path_enu_m=np.asarray(result.path_enu_m), length_m=float(length))


def warm_up(scenario: Scenario, planner: str) -> str:
    """One short plan, so the worker has the numba kernels loaded before the first upload."""
    low = np.asarray(scenario.start_enu_m, dtype=np.float64)
    return plan_leg(scenario, tuple(low), tuple(low + np.array([0.5, 0.0, 0.0])), planner).status  # type: ignore[arg-type]


def _widened(scenario: Scenario, margin_m: float) -> Scenario:
    vehicle = replace(scenario.vehicle, safety_margin_m=scenario.vehicle.safety_margin_m + margin_m)
    return replace(scenario, vehicle=vehicle)


async def plan_legs(
    scenario: Scenario, legs: Sequence[Leg], executor: Executor, planner: str, quantisation_m: float = 0.01
) -> list[LegPlan]:
    """Plan all ``legs`` in parallel on ``executor``, each by the first of these that gives an ``exact`` plan:
    the widened margin with the planner's defaults, without corner sliding, with 98 moves (these three without
    the limit-aware stage), then with it, then the true margin (and :func:`verify_dense` decides whether its
    rounded points still keep r_safe). On paper-map4 about one leg in eight comes back ``infeasible`` from the
    first (a smoothed corner a few tenths of a degree over the turn limit); the second or third fixes nearly all
    of them. The limit-aware stage (``planners.turn_search``) comes last because its path keeps to the grid's
    moves: its first and last legs can point elsewhere than the ordinary plan's, and the joints between legs
    are turns the vehicle flies too (measured: a 95 deg joint on paper-map4 where the ordinary plan's was 72)."""
    loop = asyncio.get_running_loop()
    widened = _widened(scenario, quantisation_m)
    attempts: list[tuple[Scenario, dict[str, Any]]] = [
        (widened, {"limit_search": False}),
        (widened, {"slide": False, "limit_search": False}),
        (widened, {"neighbourhood": 98, "limit_search": False}),
        (widened, {}),
        (scenario, {}),
    ]
    plans: list[LegPlan | None] = [None] * len(legs)
    for attempt, (attempt_scenario, params) in enumerate(attempts):
        todo = [i for i, p in enumerate(plans) if p is None or p.status != PlanStatus.EXACT.value]
        jobs = [
            loop.run_in_executor(
                executor, plan_leg, attempt_scenario, legs[i].start_enu_m, legs[i].goal_enu_m, planner, params
            )
            for i in todo
        ]
        for index, result in zip(todo, await asyncio.gather(*jobs), strict=True):
            if plans[index] is None or result.status == PlanStatus.EXACT.value:
                plans[index] = replace(result, attempt=attempt)
    return [p for p in plans if p is not None]


def _turn_deg(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], c: npt.NDArray[np.float64]) -> float:
    u, v = b - a, c - b
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return math.degrees(math.acos(min(max(float(np.dot(u, v)) / (nu * nv), -1.0), 1.0)))


def clearance_rounder(checker: CollisionChecker, home: Home) -> Callable[[tuple[float, float, float]], tuple[int, int]]:
    """Round a planned point to degE7 away from the obstacles: the nearest unit unless an obstacle lies within
    ``r_safe + 1 cm``; then, of the four floor/ceil combinations, the one whose distances to those obstacles
    (each capped at ``r_safe + 1 cm``, compared smallest first) are largest. So a path hugging walls at exactly
    r_safe (a corridor of the paper's maps, or a corner of two walls) stays outside them once stored."""
    world = checker.world
    comfortable = checker.r_safe_m + 0.01

    def distances(dege7: tuple[int, int], up_m: float, nearby: npt.NDArray[np.int64]) -> list[float]:
        x, y, z = _enu(dege7, up_m, home)
        found = [min(float(point_distance(x, y, z, world.kinds[o], world.params, o)), comfortable) for o in nearby]
        return sorted(found)

    def rounder(point: tuple[float, float, float]) -> tuple[int, int]:
        lat, lon, _ = pymap3d.enu2geodetic(point[0], point[1], 0.0, home.lat_deg, home.lon_deg, home.alt_amsl_m)
        exact = (float(lat) * 1e7, float(lon) * 1e7)
        nearest = (round(exact[0]), round(exact[1]))
        low = np.asarray(point) - comfortable - 0.02
        high = np.asarray(point) + comfortable + 0.02
        boxes = world.aabbs
        nearby = np.flatnonzero(np.all(boxes[:, :3] <= high, axis=1) & np.all(boxes[:, 3:] >= low, axis=1))
        if nearby.size == 0:
            return nearest
        options = [nearest] + [(math.floor(exact[0]) + i, math.floor(exact[1]) + j) for i in (0, 1) for j in (0, 1)]
        return max(options, key=lambda option: distances(option, point[2], nearby))

    return rounder


def _enu(dege7: tuple[int, int], up_m: float, home: Home) -> tuple[float, float, float]:
    east, north, _ = pymap3d.geodetic2enu(
        dege7[0] * 1e-7, dege7[1] * 1e-7, home.alt_amsl_m, home.lat_deg, home.lon_deg, home.alt_amsl_m
    )
    return float(east), float(north), up_m


def verify_dense(
    dense: DenseMission,
    scenario: Scenario,
    checker: CollisionChecker,
    launch_enu_m: tuple[float, float, float],
) -> str | None:
    """None if the dense mission as stored (degE7) is safe, else the STATUSTEXT saying why."""
    r_safe = checker.r_safe_m
    chains, columns = flight_segments(dense.items, scenario.home, launch_enu_m)
    for chain in chains:
        _repair_rounding(dense, chain, checker, scenario.home)
    for chain in chains:
        for (_, a), (seq_b, b) in itertools.pairwise(chain):
            distance, _, _ = checker.path_clearance(np.array([a, b]))
            if distance < r_safe - 1e-9:
                return f"msf: leg to wp {dense.sparse_of_dense[seq_b]} {distance:.3f} < {r_safe:g} m"
    for seq, bottom, top in columns:
        if not checker.segment_free(np.array(bottom), np.array(top)):
            kind = "take-off" if dense.items[seq].command == NAV_TAKEOFF else "landing"
            return f"msf: {kind} at wp {dense.sparse_of_dense[seq]} not clear"
    return _sharpest_turn(dense, chains, scenario.vehicle.max_turn_deg)


def _sharpest_turn(dense: DenseMission, chains: list[Chain], max_turn_deg: float) -> str | None:
    """The first turn above the vehicle's limit along the chains, judged on the planned (unrounded) points:
    the planner keeps its own corners within the limit, so this finds the joints between legs. Legs shorter
    than 1 mm are skipped, as the vehicle's own check does."""
    for chain in chains:
        points = [(seq, np.asarray(dense.planned_enu_m[seq] or point)) for seq, point in chain]
        kept = [points[0]] if points else []
        for seq, point in points[1:]:
            if float(np.linalg.norm(point - kept[-1][1])) >= 1e-3:
                kept.append((seq, point))
        for (_, a), (seq, b), (_, c) in zip(kept, kept[1:], kept[2:], strict=False):
            turn = _turn_deg(a, b, c)
            if turn > max_turn_deg + 1e-6:
                return f"msf: turn at wp {dense.sparse_of_dense[seq]} {turn:.0f} deg > {max_turn_deg:g}"
    return None


_NUDGES = [(0, 0)] + [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)]


def _repair_rounding(dense: DenseMission, chain: Chain, checker: CollisionChecker, home: Home) -> None:
    """Where rounding to degE7 pulled a leg inside r_safe, move the planner's own points at its two ends by up
    to one degE7 unit each (9 places a point, 81 for a pair of planned points, searched together): the places
    that keep most of the legs through them clear, then the least moved. Twice, for knock-on effects. Edits
    ``dense`` and ``chain`` in place; the GCS's own items are never moved."""
    r_safe = checker.r_safe_m
    base = list(dense.items)
    items = list(dense.items)

    def leg_ok(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
        return bool(checker.path_clearance(np.array([a, b]))[0] >= r_safe - 1e-9)

    def placed(seq: int, nudge: tuple[int, int]) -> tuple[MissionItem, tuple[float, float, float]]:
        moved = replace(base[seq], x_dege7=base[seq].x_dege7 + nudge[0], y_dege7=base[seq].y_dege7 + nudge[1])
        point = item_enu_m(moved, home)
        assert point is not None
        return moved, point

    for _ in range(2):
        for index in range(1, len(chain)):
            if leg_ok(chain[index - 1][1], chain[index][1]):
                continue
            movable = [p for p in (index - 1, index) if dense.generated[chain[p][0]]]
            if not movable:
                continue
            span = range(movable[0] - 1, movable[-1] + 2)
            best: tuple[tuple[int, int], list[tuple[int, MissionItem, tuple[float, float, float]]]] | None = None
            for nudges in itertools.product(_NUDGES, repeat=len(movable)):
                trial = {p: placed(chain[p][0], n) for p, n in zip(movable, nudges, strict=True)}
                points = [trial[p][1] if p in trial else chain[p][1] for p in span if 0 <= p < len(chain)]
                clear = sum(leg_ok(a, b) for a, b in itertools.pairwise(points))
                score = (clear, -sum(dx * dx + dy * dy for dx, dy in nudges))
                if best is None or score > best[0]:
                    best = (score, [(p, *trial[p]) for p in movable])
            assert best is not None
            for position, item, point in best[1]:
                items[item.seq] = item
                chain[position] = (item.seq, point)
    object.__setattr__(dense, "items", tuple(items))


Chain = list[tuple[int, tuple[float, float, float]]]
Column = tuple[int, tuple[float, float, float], tuple[float, float, float]]


def flight_segments(
    items: Sequence[MissionItem], home: Home, launch_enu_m: tuple[float, float, float]
) -> tuple[list[Chain], list[Column]]:
    """What the vehicle flies through a mission (ENU, after degE7 rounding): chains of straight legs between
    airborne points, and the vertical (seq, bottom, top) columns of take-offs and landings.

    A take-off climbs above the launch point; a landing descends at its own position (or where the vehicle is);
    a point on the ground, a landing or an RTL ends a chain."""
    chains: list[Chain] = []
    columns: list[Column] = []
    chain: Chain = []

    def close() -> None:
        nonlocal chain
        if chain:
            chains.append(chain)
        chain = []

    for item in items:
        point = item_enu_m(item, home)
        if item.command == NAV_TAKEOFF:
            close()
            top = (launch_enu_m[0], launch_enu_m[1], point[2] if point is not None else 2.5)
            columns.append((item.seq, (launch_enu_m[0], launch_enu_m[1], 0.0), top))
            chain = [(item.seq, top)]
        elif item.command == NAV_LAND:
            if chain:
                last = chain[-1][1]
                has_position = point is not None and (item.x_dege7 != 0 or item.y_dege7 != 0)
                x, y = (point[0], point[1]) if point is not None and has_position else (last[0], last[1])
                chain.append((item.seq, (x, y, last[2])))
                columns.append((item.seq, (x, y, 0.0), (x, y, last[2])))
            close()
        elif item.command == NAV_RTL:
            close()
        elif point is not None and point[2] > GROUND_M:
            chain.append((item.seq, point))
        elif point is not None:
            close()
    close()
    return chains, columns
