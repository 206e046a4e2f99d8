"""One benchmark episode: a pure function of (suite seed, index) and the paper's maps.

1. The tier (``tiers.tier_of(index)``) picks the static world (``worlds``); start and goal are drawn and the
   global path is planned with ``planners.plan`` (drawn again until the plan is ``exact``).
2. The nominal trajectory flies that path at cruise speed from ``DEPART_S`` (the vehicle has armed, taken off
   and switched to offboard by then: a ground loop holds at the start until this simulation time).
3. The movers are anchored on the nominal trajectory (``movers``, ``placement``); a mover closer than 3 m to the
   start at departure or to the goal at the nominal arrival, within 2 m of the take-off column before departure,
   or within 1 m of the landing column in the 10 s after arrival is drawn again (at most 20 times, then left out).
   The columns themselves keep ``r_safe`` from the static obstacles (a world whose take-off or landing column
   crosses one is drawn again: the vehicle climbs straight up to the start before departure).
4. The certificate (``planners.spacetime.certify``) searches a trajectory to the goal within 3x the nominal time,
   flyable within every limit of the vehicle (speed, acceleration, course rate, climb angle);
   the bite check measures how close the nominal trajectory (no avoidance) comes to the movers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from msf_gcs.suite.movers import MOVERS
from msf_gcs.suite.placement import Nominal
from msf_gcs.suite.tiers import Tier, tier_of
from msf_gcs.suite.worlds import (
    WALL_X,
    column_clearance,
    corridor_world,
    dense_world,
    doors_world,
    map1_world,
    open_world,
)
from planners import PlanStatus, Scenario, VehicleLimits, load_scenario, plan
from planners.dynamic import positions_enu_m
from planners.spacetime import Certificate, SpaceTimeParams, certify
from planners.world import CollisionChecker, build_world
from sim.scenario import read_scenario

__all__ = ["DEPART_S", "TIME_LIMIT_FACTOR", "Episode", "callsign", "generate_episode", "nominal_clearance"]

DEPART_S = 8.0
TIME_LIMIT_FACTOR = 3.0
BITE_DT_S = 0.02
NOISY_TRAFFIC = {"rate_hz": 2.0, "latency_s": 0.25, "pos_sigma_m": 0.2, "vel_sigma_mps": 0.2, "dropout": 0.05}
_WORLDS = {"T0": (map1_world,), "T1": (open_world,), "T2": (open_world,), "T3": (dense_world,),
           "T4": (open_world,), "T5": (corridor_world, dense_world), "T6": (doors_world,)}  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class Episode:
    """The scenario (``msf-scenario/1`` mapping), its manifest entry and the certificate."""

    index: int
    tier: Tier
    scenario: dict[str, Any]
    entry: dict[str, Any]
    nominal: Nominal
    certificate: Certificate


def callsign(index: int, mover: int) -> str:
    """Globally unique 8-character id of mover ``mover`` of episode ``index`` (``e`` + 4 hex + ``m`` + 2)."""
    return f"e{index & 0xFFFF:04x}m{mover:02d}"


def _planned(
    tier: Tier, maps: Mapping[str, Mapping[str, Any]], rng: np.random.Generator
) -> tuple[dict[str, Any], Scenario, np.ndarray]:
    builders = _WORLDS[tier.key]
    for _ in range(50):
        world = builders[int(rng.integers(len(builders)))](maps, rng)
        scenario = load_scenario(world)
        r_safe = scenario.vehicle.r_safe_m
        if (
            min(column_clearance(scenario, scenario.start_enu_m), column_clearance(scenario, scenario.goal_enu_m))
            < r_safe
        ):
            continue  # the take-off or landing column crosses a static obstacle
        result = plan(scenario)
        if result.status is PlanStatus.EXACT:
            return world, scenario, np.asarray(result.path_enu_m, dtype=np.float64)
    raise RuntimeError(f"{tier.key}: no exact plan in 50 draws of the world")  # a generator bug, not user input


def _column_gap(centres: np.ndarray, top: np.ndarray, floor_z: float) -> np.ndarray:
    """Distance from points ``(n, 3)`` to the vertical segment from ``top`` down to ``floor_z``."""
    z = np.clip(centres[:, 2], floor_z, top[2])
    return np.asarray(
        np.linalg.norm(centres - np.stack([np.full_like(z, top[0]), np.full_like(z, top[1]), z], 1), axis=1)
    )


def _clear_of_ends(obstacle: Any, scenario: Scenario, nominal: Nominal) -> bool:
    start, goal = np.asarray(scenario.start_enu_m), np.asarray(scenario.goal_enu_m)
    floor = scenario.bounds.min_enu_m[2]
    arrive = nominal.depart_s + nominal.duration_s
    r = obstacle.radius_m
    before, _ = obstacle.states(np.arange(0.0, nominal.depart_s + 1e-9, 0.1))
    landing, _ = obstacle.states(np.arange(arrive, arrive + 10.0, 0.1))
    at_depart = obstacle.position_enu_m(nominal.depart_s)
    at_arrive = obstacle.position_enu_m(arrive)
    return bool(
        _column_gap(before, start, floor).min() - r >= 2.0
        and np.linalg.norm(at_depart - start) - r >= 3.0
        and np.linalg.norm(at_arrive - goal) - r >= 3.0
        and _column_gap(landing, goal, floor).min() - r >= 1.0
    )


def _hints(tier: Tier, scenario: Scenario, nominal: Nominal) -> dict[str, np.ndarray]:
    arcs = np.arange(0.15, 0.9, 0.01) * nominal.length_m
    if tier.key == "T6":
        points = nominal.at_arc(arcs)
        inside = np.flatnonzero((points[:, 0] >= WALL_X[0]) & (points[:, 0] <= WALL_X[1]))
        s = float(arcs[inside[len(inside) // 2]]) if inside.size else 0.5 * nominal.length_m
        through = nominal.at_arc(s)[0]
        doors = [float(v) for v in scenario.note.split("y = ")[1].replace(" m", "").split(" and ")]
        door_y = min(doors, key=lambda y: abs(y - through[1]))
        return {"arcs": np.array([s]), "door": np.array([through[0], door_y, 3.0])}
    if tier.key == "T5":
        checker = CollisionChecker(build_world(scenario))
        clearance = np.array([checker.clearance(p) for p in nominal.at_arc(arcs)])
        return {"arcs": arcs[clearance < scenario.vehicle.r_safe_m + 2.0]}
    return {"arcs": np.zeros(0)}


def _movers(
    index: int, tier: Tier, world: dict[str, Any], scenario: Scenario, nominal: Nominal, rng: np.random.Generator
) -> list[dict[str, Any]]:
    factory, (fewest, most) = MOVERS[tier.key]
    bounds = (np.asarray(scenario.bounds.min_enu_m), np.asarray(scenario.bounds.max_enu_m))
    hints = _hints(tier, scenario, nominal)
    shell = {key: world[key] for key in ("format", "bounds", "start", "goal", "home")}
    movers: list[dict[str, Any]] = []
    for _ in range(int(rng.integers(fewest, most + 1))):
        for _attempt in range(20):
            group = factory(nominal, rng, bounds, hints)
            if group is None:
                continue
            named = [{"id": callsign(index, len(movers) + j), **m} for j, m in enumerate(group)]
            parsed = load_scenario({**shell, "dynamic_obstacles": named}).dynamic_obstacles
            if all(_clear_of_ends(o, scenario, nominal) for o in parsed):
                movers.extend(named)
                break
    return movers


def nominal_clearance(scenario: Scenario, nominal: Nominal) -> float:
    """Smallest surface distance (m) from the nominal trajectory to any mover, sampled every 20 ms from
    departure to arrival (``inf`` without movers): the vehicle collides when it is below ``vehicle.radius_m``."""
    if not scenario.dynamic_obstacles:
        return math.inf
    times = np.arange(nominal.depart_s, nominal.depart_s + nominal.duration_s + BITE_DT_S, BITE_DT_S)
    own = nominal.position(times)
    centres = positions_enu_m([d.motion for d in scenario.dynamic_obstacles], times)
    radii = np.array([d.radius_m for d in scenario.dynamic_obstacles])
    return float((np.linalg.norm(centres - own[:, None, :], axis=2) - radii).min())


def _finite(value: float) -> float | None:
    return round(value, 4) if math.isfinite(value) else None


def _certificate_entry(cert: Certificate, params: SpaceTimeParams, vehicle: VehicleLimits) -> dict[str, Any]:
    return {
        "status": cert.status.value,
        "duration_s": _finite(cert.duration_s),
        "min_clearance_m": _finite(cert.min_clearance_m),
        "min_static_m": _finite(cert.min_static_m),
        "min_dynamic_m": _finite(cert.min_dynamic_m),
        "expansions": cert.expansions,
        "time_limit_s": round(params.time_limit_s, 3),
        "lattice": {"resolution_m": params.resolution_m, "dt_s": params.dt_s},
        # the search's model: speed, acceleration, course rate and climb angle all within the vehicle's limits
        "limits": {
            "max_speed_mps": vehicle.max_speed_mps,
            "max_accel_mps2": vehicle.max_accel_mps2,
            "max_course_rate_dps": vehicle.max_yaw_rate_dps,
            "max_pitch_deg": vehicle.max_pitch_deg,
        },
        "measured": dict(cert.limits),
    }


def generate_episode(seed: int, index: int, maps: Mapping[str, Mapping[str, Any]]) -> Episode:
    """Episode ``index`` of the suite ``seed`` (``maps``: the paper's maps by name, ``paper-map1`` ... ``6``)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    tier = tier_of(index)
    world, static, path = _planned(tier, maps, rng)
    nominal = Nominal(path_enu_m=path, speed_mps=static.vehicle.cruise_speed_mps, depart_s=DEPART_S)
    movers = _movers(index, tier, world, static, nominal, rng)
    name = f"ep{index:04d}-{tier.key}-{tier.name}"
    doc = {**world, "name": name, "dynamic_obstacles": movers}
    doc["note"] = (
        f"msf-gcs scenarios generate: seed {seed}, episode {index}, tier {tier.key} ({tier.description}); the "
        f"vehicle leaves the start at t = {DEPART_S:g} s. {world.get('note', '')}".strip()
    )
    if tier.key in ("T4", "T5"):
        doc["traffic"] = {**NOISY_TRAFFIC, "seed": int(rng.integers(0, 2**31 - 1))}
    scenario = load_scenario(doc)
    read_scenario(doc)  # the simulator's own reader must accept it too
    params = SpaceTimeParams(time_limit_s=TIME_LIMIT_FACTOR * nominal.duration_s)
    cert = certify(scenario, depart_s=DEPART_S, params=params)
    closest = nominal_clearance(scenario, nominal)
    entry = {
        "index": index,
        "file": f"{name}.json",
        "tier": tier.key,
        "tier_name": tier.name,
        "world": world["name"],
        "movers": len(movers),
        "static_obstacles": len(scenario.obstacles),
        "depart_s": DEPART_S,
        "nominal_length_m": round(nominal.length_m, 3),
        "nominal_time_s": round(nominal.duration_s, 3),
        "nominal_min_distance_m": _finite(closest),
        "nominal_collides": bool(closest < scenario.vehicle.radius_m),
        "certified": cert.found,
        "certificate": _certificate_entry(cert, params, scenario.vehicle),
        "traffic": "noisy" if "traffic" in doc else "exact",
        "traffic_registry": {d.id: d.radius_m for d in scenario.dynamic_obstacles},
    }
    return Episode(index=index, tier=tier, scenario=doc, entry=entry, nominal=nominal, certificate=cert)
