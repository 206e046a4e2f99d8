"""Moving obstacles: the motion kinds of ``msf-scenario/1`` (analytic checks) and the ``traffic`` block."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from planners import Traffic, load_scenario, scenario_to_dict
from planners.dynamic import (
    CircleMotion,
    ErraticMotion,
    LineMotion,
    WaypointsMotion,
    max_speed_mps,
    motion_states,
    positions_enu_m,
    velocities_enu_mps,
)


def base(dynamic: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """A 20 x 10 x 8 m free world with the given moving obstacles."""
    return {
        "format": "msf-scenario/1",
        "bounds": {"min": [0, 0, 0], "max": [20, 10, 8]},
        "start": [1, 1, 2],
        "goal": [19, 9, 2],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0},
        "dynamic_obstacles": dynamic,
        **extra,
    }


EVERY_KIND: list[dict[str, Any]] = [
    {
        "id": "c",
        "radius_m": 0.5,
        "center": [10, 5, 4],
        "motion": {"type": "circle", "radius_m": 3, "speed_mps": [0.2, 1.5], "seed": 4},
    },
    {"id": "l", "radius_m": 0.5, "motion": {"type": "line", "start": [3, 2, 1], "velocity_mps": [1.7, -0.9, 0.4]}},
    {
        "id": "w",
        "radius_m": 1.0,
        "motion": {
            "type": "waypoints",
            "points": [[2, 2, 2], [8, 2, 2], [8, 8, 5]],
            "speed_mps": 1.5,
            "dwell_s": [1, 0, 2.5],
            "loop": True,
        },
    },
    {"id": "w1", "radius_m": 0.3, "motion": {"type": "waypoints", "points": [[5, 5, 5], [6, 5, 5]], "speed_mps": 0.5}},
    {
        "id": "e",
        "radius_m": 0.5,
        "motion": {
            "type": "erratic",
            "start": [10, 5, 4],
            "speed_mps": 2.5,
            "period_s": 0.7,
            "turn_max_deg": 90,
            "climb_mps": 0.5,
            "seed": 9,
        },
    },
]


def test_every_kind_loads_and_round_trips() -> None:
    scenario = load_scenario(base(EVERY_KIND, traffic={"rate_hz": 4, "latency_s": 0.25, "dropout": 0.1, "seed": 3}))
    kinds = [type(d.motion) for d in scenario.dynamic_obstacles]
    assert kinds == [CircleMotion, LineMotion, WaypointsMotion, WaypointsMotion, ErraticMotion]
    assert scenario.traffic == Traffic(rate_hz=4.0, latency_s=0.25, dropout=0.1, seed=3)
    assert load_scenario(scenario_to_dict(scenario)) == scenario
    assert load_scenario(base([])).traffic == Traffic()  # the documented defaults


def test_line_bounces_specularly_off_the_shrunk_bounds() -> None:
    obstacle = load_scenario(base([EVERY_KIND[1]])).dynamic_obstacles[0]
    # x: 3 + 1.7 t reaches 19.5 (20 - r) at t = 16.5/1.7; after that it comes back at the same speed
    t_wall = 16.5 / 1.7
    pos, vel = obstacle.states([t_wall - 1.0, t_wall + 1.0])
    assert pos[0, 0] == pytest.approx(19.5 - 1.7) and pos[1, 0] == pytest.approx(19.5 - 1.7)
    assert vel[0, 0] == pytest.approx(1.7) and vel[1, 0] == pytest.approx(-1.7)
    # y: 2 - 0.9 t hits 0.5 at t = 1.5/0.9 and bounces; z climbs 0.4 m/s from 1 to 7.5
    assert obstacle.position_enu_m(1.5 / 0.9 + 2.0)[1] == pytest.approx(0.5 + 1.8)
    t = np.linspace(0.0, 120.0, 4001)
    pos, vel = obstacle.states(t)
    assert np.all(pos >= 0.5 - 1e-9) and np.all(pos <= np.array([19.5, 9.5, 7.5]) + 1e-9)
    np.testing.assert_allclose(np.abs(vel), np.broadcast_to([1.7, 0.9, 0.4], vel.shape))
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert steps.max() <= math.sqrt(1.7**2 + 0.9**2 + 0.4**2) * (t[1] - t[0]) + 1e-9  # continuous: no jumps


def test_waypoints_dwell_legs_and_loop() -> None:
    m = load_scenario(base([EVERY_KIND[2]])).dynamic_obstacles[0].motion
    assert isinstance(m, WaypointsMotion)
    # timeline: dwell 1 s at p0, 4 s leg (6 m), dwell 0 at p1, leg of sqrt(36 + 9) m, dwell 2.5 s, closing leg
    leg2 = math.sqrt(45.0) / 1.5
    closing = math.dist((8, 8, 5), (2, 2, 2)) / 1.5
    period = 1.0 + 4.0 + leg2 + 2.5 + closing
    times = [0.0, 0.99, 3.0, 5.0 + leg2 / 2, 5.0 + leg2 + 1.0, period - closing / 2, period + 0.5, 3 * period + 3.0]
    pos, vel = motion_states(m, times)
    expected = [(2, 2, 2), (2, 2, 2), (5, 2, 2), (8, 5, 3.5), (8, 8, 5), (5, 5, 3.5), (2, 2, 2), (5, 2, 2)]
    np.testing.assert_allclose(pos, expected, atol=1e-9)
    np.testing.assert_allclose(vel[0], 0.0)
    np.testing.assert_allclose(vel[2], [1.5, 0, 0])
    np.testing.assert_allclose(np.linalg.norm(vel[[3, 5]], axis=1), 1.5)
    np.testing.assert_allclose(vel[4], 0.0)


def test_waypoints_without_loop_stay_at_the_last_point() -> None:
    m = load_scenario(base([EVERY_KIND[3]])).dynamic_obstacles[0].motion
    pos, vel = motion_states(m, [0.0, 1.0, 2.0, 2.5, 1000.0])
    np.testing.assert_allclose(pos[:, 0], [5.0, 5.5, 6.0, 6.0, 6.0])
    np.testing.assert_allclose(vel[:, 0], [0.5, 0.5, 0.0, 0.0, 0.0])
    hover = WaypointsMotion(points_enu_m=((3.0, 4.0, 5.0),), speed_mps=1.0, dwell_s=(20.0,))
    np.testing.assert_allclose(motion_states(hover, [0.0, 10.0, 99.0])[0], [[3, 4, 5]] * 3)


def test_erratic_is_seeded_piecewise_constant_and_stays_inside() -> None:
    raw = EVERY_KIND[4]
    a = load_scenario(base([raw])).dynamic_obstacles[0]
    b = load_scenario(base([copy.deepcopy(raw)])).dynamic_obstacles[0]
    t = np.arange(0.0, 60.0, 0.05)
    pa, va = a.states(t)
    np.testing.assert_array_equal(pa, b.states(t)[0])  # same seed: same motion
    np.testing.assert_array_equal(pa[500:], a.states(t[500:])[0])  # evaluation window does not matter
    other = copy.deepcopy(raw)
    other["motion"]["seed"] = 10
    assert not np.allclose(pa, load_scenario(base([other])).dynamic_obstacles[0].states(t)[0])
    np.testing.assert_allclose(np.hypot(va[:, 0], va[:, 1]), 2.5)  # horizontal speed is constant
    assert np.all(np.abs(va[:, 2]) <= 0.5)
    assert np.all(pa >= 0.5 - 1e-9) and np.all(pa <= np.array([19.5, 9.5, 7.5]) + 1e-9)
    # within a period the velocity is constant (bounces aside); across periods the heading turns <= 90 deg
    inside = np.floor(t / 0.7) == np.floor((t + 0.05) / 0.7)
    same = np.all(np.isclose(np.abs(va[1:]), np.abs(va[:-1])), axis=1)
    assert np.mean(same[inside[:-1]]) > 0.99
    turns = []
    for k in range(1, 40):
        before, after = motion_states(a.motion, [k * 0.7 - 1e-6, k * 0.7])[1]
        turns.append(
            abs(math.remainder(math.atan2(after[1], after[0]) - math.atan2(before[1], before[0]), 2 * math.pi))
        )
    assert max(t for t in turns if t < math.radians(91)) <= math.radians(90) + 1e-6
    assert sum(t < math.radians(91) for t in turns) >= 30  # bounces flip a component: those can turn more


def test_circle_keeps_its_definition() -> None:
    m = load_scenario(base([EVERY_KIND[0]])).dynamic_obstacles[0].motion
    pos, vel = motion_states(m, np.linspace(0.0, 30.0, 301))
    np.testing.assert_allclose(np.hypot(pos[:, 0] - 10.0, pos[:, 1] - 5.0), 3.0)
    np.testing.assert_allclose(pos[0], [13.0, 5.0, 4.0])
    speeds = np.random.default_rng(4).uniform(0.2, 1.5, size=31)
    np.testing.assert_allclose(np.linalg.norm(vel[5]), speeds[0])
    np.testing.assert_allclose(np.linalg.norm(vel[15]), speeds[1])


def test_batch_functions_and_speed_bounds() -> None:
    scenario = load_scenario(base(EVERY_KIND))
    motions = [d.motion for d in scenario.dynamic_obstacles]
    t = np.linspace(0.0, 50.0, 1001)
    pos, vel = positions_enu_m(motions, t), velocities_enu_mps(motions, t)
    assert pos.shape == vel.shape == (1001, 5, 3)
    for k, motion in enumerate(motions):
        np.testing.assert_array_equal(pos[:, k], motion_states(motion, t)[0])
        assert np.linalg.norm(vel[:, k], axis=1).max() <= max_speed_mps(motion) + 1e-9
    with pytest.raises(ValueError, match="t_s"):
        positions_enu_m(motions, [-1.0])
    with pytest.raises(ValueError, match="t_s"):
        motion_states(motions[0], [math.nan])


def _with(index: int, change: Any) -> dict[str, Any]:
    data = base(copy.deepcopy(EVERY_KIND))
    change(data["dynamic_obstacles"][index])
    return data


# (scenario, the field path the one-line error must start with); shared with tests/sim/test_motion.py
BAD_INPUTS: list[tuple[dict[str, Any], str]] = [
    (_with(1, lambda d: d["motion"].update(velocity_mps=[1, "x", 0])), "dynamic_obstacles[1].motion.velocity_mps[1]"),
    (_with(1, lambda d: d["motion"].update(start=[0.2, 2, 1])), "dynamic_obstacles[1].motion.start[0]"),
    (_with(1, lambda d: d["motion"].update(bounce=True)), "dynamic_obstacles[1].motion"),
    (_with(1, lambda d: d.update(center=[1, 1, 1])), "dynamic_obstacles[1].center"),
    (_with(1, lambda d: d.update(radius_m=4.5)), "dynamic_obstacles[1].radius_m"),
    (_with(0, lambda d: d.pop("center")), "dynamic_obstacles[0]"),
    (_with(0, lambda d: d["motion"].update(type="spiral")), "dynamic_obstacles[0].motion.type"),
    (_with(0, lambda d: d.update(motion=3)), "dynamic_obstacles[0].motion"),
    (_with(0, lambda d: d.update(id="much-too-long")), "dynamic_obstacles[0].id"),
    (_with(0, lambda d: d.update(id="")), "dynamic_obstacles[0].id"),
    (_with(0, lambda d: d["motion"].update(seed=-1)), "dynamic_obstacles[0].motion.seed"),
    (_with(2, lambda d: d["motion"].update(points=[])), "dynamic_obstacles[2].motion.points"),
    (_with(2, lambda d: d["motion"]["points"].append([1, 2])), "dynamic_obstacles[2].motion.points[3]"),
    (_with(2, lambda d: d["motion"].update(dwell_s=[1, 2])), "dynamic_obstacles[2].motion.dwell_s"),
    (_with(2, lambda d: d["motion"].update(dwell_s=[1, -2, 0])), "dynamic_obstacles[2].motion.dwell_s[1]"),
    (_with(2, lambda d: d["motion"].update(loop="yes")), "dynamic_obstacles[2].motion.loop"),
    (_with(2, lambda d: d["motion"].update(speed_mps=0)), "dynamic_obstacles[2].motion.speed_mps"),
    (_with(4, lambda d: d["motion"].update(period_s=0.001)), "dynamic_obstacles[4].motion.period_s"),
    (_with(4, lambda d: d["motion"].update(turn_max_deg=200)), "dynamic_obstacles[4].motion.turn_max_deg"),
    (_with(4, lambda d: d["motion"].update(climb_mps=-1)), "dynamic_obstacles[4].motion.climb_mps"),
    (_with(4, lambda d: d["motion"].update(speed_mps=-1)), "dynamic_obstacles[4].motion.speed_mps"),
    (_with(4, lambda d: d["motion"].pop("start")), "dynamic_obstacles[4].motion"),
    (_with(4, lambda d: d["motion"].update(start=[10, 5, 7.9])), "dynamic_obstacles[4].motion.start[2]"),
    (base([], traffic={"rate_hz": 0}), "traffic.rate_hz"),
    (base([], traffic={"latency_s": -0.1}), "traffic.latency_s"),
    (base([], traffic={"dropout": 1.5}), "traffic.dropout"),
    (base([], traffic={"pos_sigma_m": "big"}), "traffic.pos_sigma_m"),
    (base([], traffic={"seed": 1.5}), "traffic.seed"),
    (base([], traffic={"jitter": 1}), "traffic"),
    (base([], traffic=[]), "traffic"),
]


@pytest.mark.parametrize(("data", "field"), BAD_INPUTS, ids=[f for _, f in BAD_INPUTS])
def test_bad_motion_and_traffic_fields_are_named(data: dict[str, Any], field: str) -> None:
    with pytest.raises(ValueError) as error:
        load_scenario(data)
    message = str(error.value)
    assert message.startswith(field + ":"), message
    assert "\n" not in message
