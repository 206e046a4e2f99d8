"""The simulator's motion model and reader against the planner's: two independent implementations of the
format must give the same positions, velocities and verdicts."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

from planners import load_scenario
from sim.scenario import SimTraffic, read_scenario
from sim.world import World

from ..planners.test_dynamic import BAD_INPUTS, EVERY_KIND, base


def _random_obstacles(rng: np.random.Generator, count: int) -> list[dict[str, Any]]:
    """Moving obstacles of every kind with random parameters inside the 20 x 10 x 8 m test world."""
    out: list[dict[str, Any]] = []
    for k in range(count):
        radius = float(rng.choice([0.3, 0.5, 1.0]))
        start = [float(rng.uniform(1.0, 19.0)), float(rng.uniform(1.0, 9.0)), float(rng.uniform(1.0, 7.0))]
        kind = k % 4
        if kind == 0:
            motion = {
                "type": "circle",
                "radius_m": float(rng.uniform(0, 4)),
                "speed_mps": [0.0, float(rng.uniform(0, 2))],
                "seed": k,
            }
            out.append({"id": f"o{k}", "radius_m": radius, "center": start, "motion": motion})
            continue
        if kind == 1:
            motion = {"type": "line", "start": start, "velocity_mps": rng.uniform(-3, 3, 3).tolist()}
        elif kind == 2:
            points = rng.uniform([0, 0, 0], [20, 10, 8], size=(int(rng.integers(1, 5)), 3)).tolist()
            dwell = rng.choice([0.0, 0.5, 3.0], size=len(points)).tolist()
            motion = {
                "type": "waypoints",
                "points": points,
                "speed_mps": float(rng.uniform(0.2, 3)),
                "dwell_s": dwell,
                "loop": bool(k % 3),
            }
        else:
            motion = {
                "type": "erratic",
                "start": start,
                "speed_mps": float(rng.uniform(0, 3)),
                "period_s": float(rng.uniform(0.2, 2)),
                "turn_max_deg": float(rng.uniform(0, 180)),
                "climb_mps": float(rng.uniform(0, 0.5)),
                "seed": k,
            }
        out.append({"id": f"o{k}", "radius_m": radius, "motion": motion})
    return out


def test_simulator_and_planner_agree_on_every_motion_kind() -> None:
    rng = np.random.default_rng(7)
    data = base([*copy.deepcopy(EVERY_KIND), *_random_obstacles(rng, 40)])
    planned = load_scenario(data).dynamic_obstacles
    world = World(read_scenario(data))
    times = np.sort(np.concatenate([rng.uniform(0.0, 200.0, 400), [0.0, 1.0, 2.0, 7.0]]))
    for obstacle, track in zip(planned, world.tracks, strict=True):
        assert obstacle.id == track.spec.id
        pos, vel = obstacle.states(times)
        for i, t in enumerate(times):
            sim_pos, sim_vel = track.state(float(t))
            np.testing.assert_allclose(sim_pos, pos[i], atol=1e-8, err_msg=f"{obstacle.id} at {t}")
            np.testing.assert_allclose(sim_vel, vel[i], atol=1e-8, err_msg=f"{obstacle.id} at {t}")


@pytest.mark.parametrize(("data", "field"), BAD_INPUTS, ids=[f for _, f in BAD_INPUTS])
def test_simulator_reader_names_the_same_field(data: dict[str, Any], field: str) -> None:
    with pytest.raises(ValueError) as error:
        read_scenario(data)
    message = str(error.value)
    assert message.startswith(field + ":"), message
    assert "\n" not in message


def test_traffic_block_defaults_and_values() -> None:
    assert read_scenario(base([])).traffic == SimTraffic()
    given = {"rate_hz": 5, "latency_s": 1.5, "pos_sigma_m": 0.2, "vel_sigma_mps": 0.1, "dropout": 0.25, "seed": 8}
    assert read_scenario(base([], traffic=given)).traffic == SimTraffic(**given)
