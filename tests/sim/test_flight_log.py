"""The JSONL flight log is strict JSON and carries every moving obstacle's true centre per state record, so that
a flight can be checked without the simulator's own distance code."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from planners import load_scenario
from sim import Simulator, parse_url
from sim.runner import json_line
from sim.scenario import read_scenario

from ..planners.test_dynamic import EVERY_KIND, base


def _strict(token: str) -> float:
    raise AssertionError(f"non-JSON constant {token} in the log")


def test_log_is_strict_json_with_dynamic_positions(tmp_path: Path) -> None:
    data = base(EVERY_KIND)  # no static obstacles: the nearest static distance is undefined
    log = tmp_path / "flight.jsonl"
    with Simulator(read_scenario(data), [parse_url("udpin:127.0.0.1:0")], log_path=log) as sim:
        for _ in range(300):
            sim.tick()
    records = [json.loads(line, parse_constant=_strict) for line in log.read_text().splitlines()]
    states = [r for r in records if "pos_enu_m" in r]
    assert len(states) == 30
    truth = load_scenario(data).dynamic_obstacles
    for record in states:
        assert record["nearest_static_m"] is None
        assert set(record["dynamic_enu_m"]) == {d.id for d in truth}
        for obstacle in truth:
            centre = obstacle.position_enu_m(record["t"])
            np.testing.assert_allclose(record["dynamic_enu_m"][obstacle.id], centre, atol=1e-4)
            pos = np.asarray(record["pos_enu_m"])
            distance = max(float(np.linalg.norm(pos - centre)) - obstacle.radius_m, 0.0)
            assert math.isclose(record["dynamic_m"][obstacle.id], distance, abs_tol=2e-4)


def test_non_finite_numbers_become_null() -> None:
    line = json_line({"a": math.inf, "b": [1.0, math.nan, {"c": -math.inf}], "d": 2})
    assert json.loads(line, parse_constant=_strict) == {"a": None, "b": [1.0, None, {"c": None}], "d": 2}
