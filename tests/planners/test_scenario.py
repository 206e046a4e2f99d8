"""Scenario loading: the paper maps load, and every kind of bad input names its field."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planners import Box, Cylinder, Sphere, load_scenario, scenario_to_dict


def test_every_shipped_scenario_loads(scenario_dir: Path) -> None:
    files = sorted(scenario_dir.glob("*.json"))
    assert len(files) >= 7
    for path in files:
        scenario = load_scenario(path)
        assert scenario.name == path.stem


def test_map4_has_500_obstacles(scenario_dir: Path) -> None:
    scenario = load_scenario(scenario_dir / "paper-map4.json")
    assert len(scenario.obstacles) == 500
    assert scenario.vehicle.r_safe_m == pytest.approx(0.5)
    assert scenario.start_enu_m == (2.0, 2.0, 3.0)


def test_obstacle_kinds_are_typed(map1_dict: dict[str, Any]) -> None:
    kinds = {type(o) for o in load_scenario(map1_dict).obstacles}
    assert kinds == {Box, Cylinder, Sphere}


def test_round_trip_through_dict(scenario_dir: Path) -> None:
    scenario = load_scenario(scenario_dir / "paper-dynamic.json")
    again = load_scenario(json.loads(json.dumps(scenario_to_dict(scenario))))
    assert again == scenario


def test_defaults_fill_missing_optional_fields(map1_dict: dict[str, Any]) -> None:
    data = copy.deepcopy(map1_dict)
    for key in ("vehicle", "resolution_m", "name", "note", "frame"):
        data.pop(key)
    scenario = load_scenario(data)
    assert scenario.resolution_m == 1.0
    assert scenario.vehicle.max_pitch_deg == 45.0
    assert scenario.dynamic_obstacles == ()


def _mutated(base: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    data = copy.deepcopy(base)
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


_DELETE = object()

BAD_INPUTS = [
    (("format",), "msf-scenario/2", "format"),
    (("colour",), "red", "unknown field(s) 'colour'"),
    (("start",), _DELETE, "missing required field(s) 'start'"),
    (("resolution_m",), "1", "resolution_m: must be a number"),
    (("resolution_m",), float("nan"), "resolution_m: must be finite"),
    (("resolution_m",), -1.0, "resolution_m: must be > 0"),
    (("vehicle", "max_speed_mps"), float("inf"), "vehicle.max_speed_mps: must be finite"),
    (("vehicle", "radius_m"), -0.3, "vehicle.radius_m: must be >= 0"),
    (("vehicle", "max_pitch_deg"), 120.0, "vehicle.max_pitch_deg"),
    (("vehicle", "wingspan_m"), 1.0, "vehicle: unknown field(s) 'wingspan_m'"),
    (("obstacles", 0, "type"), "cone", "obstacles[0].type: unknown obstacle type 'cone'"),
    (("obstacles", 0, "max"), [1, 1, 1], "obstacles[0].max[0]: negative size"),
    (("obstacles", 6, "radius"), -1.5, "obstacles[6].radius: must be >= 0"),
    (("obstacles", 6, "z_max"), -5, "obstacles[6].z_max: negative height"),
    (("obstacles", 8, "center"), [1, 2], "obstacles[8].center: must be a list of 3 numbers"),
    (("bounds", "max"), [20, 20, -1], "bounds.max[2]: must be greater"),
    (("start",), [2, 2, 30], "start[2]: outside the bounds by 10 m"),
    (("goal",), [-1, 19, 10], "goal[0]: outside the bounds by 1 m"),
    (("goal",), [5.5, 6.5, 6.0], "goal: inside the clearance of obstacles[0]"),
    (("start",), [5.0, 4.8, 3.0], "start: inside the clearance of obstacles[0] (box): 0.200 m"),
    (("home", "lat_deg"), 91.0, "home.lat_deg: must be in [-90, 90]"),
    (("dynamic_obstacles",), [{"id": "a", "radius_m": 0.5, "center": [1, 1, 1]}], "dynamic_obstacles[0]: missing"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD_INPUTS)
def test_bad_input_names_the_field(map1_dict: dict[str, Any], path: tuple[Any, ...], value: Any, message: str) -> None:
    with pytest.raises(ValueError, match=None) as info:
        load_scenario(_mutated(map1_dict, path, value))
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('"resolution_m": 1.0', '"resolution_m": NaN', "resolution_m: NaN is not a finite number"),
        ('"start": [', '"start": [Infinity, ', "start[0]: Infinity is not a finite number"),
        ('"goal": [', '"goal": [1, -Infinity, ', "goal[1]: -Infinity is not a finite number"),
        ('"name": "paper-map1"', '"name": NaN', "name: NaN is not a finite number"),
        ('"resolution_m": 1.0', '"resolution_m": 1e999', "resolution_m: inf is not a finite number"),
    ],
)
def test_non_finite_json_literal_names_the_field(
    tmp_path: Path, scenario_dir: Path, old: str, new: str, message: str
) -> None:
    """NaN, Infinity and -Infinity (Python's json reads them; JSON has none) get the one-line error naming the
    field, as every other bad value does and as the service's JSON edge says."""
    text = (scenario_dir / "paper-map1.json").read_text()
    assert old in text
    path = tmp_path / "nan.json"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError) as info:
        load_scenario(path)
    assert str(info.value) == message


def test_non_finite_json_literal_in_an_obstacle(tmp_path: Path, map1_dict: dict[str, Any]) -> None:
    first_box = next(i for i, o in enumerate(map1_dict["obstacles"]) if o["type"] == "box")
    map1_dict["obstacles"][first_box]["max"][0] = "@here@"
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(map1_dict).replace('"@here@"', "NaN"))
    with pytest.raises(ValueError, match=rf"^obstacles\[{first_box}\]\.max\[0\]: NaN is not a finite number$"):
        load_scenario(path)


def test_unreadable_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="cannot read"):
        load_scenario(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    with pytest.raises(ValueError, match=r"invalid JSON .* line 1"):
        load_scenario(broken)


def test_dynamic_obstacle_motion_is_a_pure_function_of_time(scenario_dir: Path) -> None:
    obstacle = load_scenario(scenario_dir / "paper-dynamic.json").dynamic_obstacles[0]
    start = obstacle.position_enu_m(0.0)
    np.testing.assert_allclose(start, [9.0, 3.0, 4.0])
    later = [obstacle.position_enu_m(t) for t in (0.5, 1.0, 7.25)]
    again = [obstacle.position_enu_m(t) for t in (7.25, 1.0, 0.5)][::-1]
    np.testing.assert_array_equal(np.array(later), np.array(again))
    radii = [np.hypot(p[0] - 6.0, p[1] - 3.0) for p in later]
    np.testing.assert_allclose(radii, 3.0)
    with pytest.raises(ValueError, match="t_s"):
        obstacle.position_enu_m(-1.0)
