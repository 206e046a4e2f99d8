"""The simulator's own scenario reader: paper files load, bad fields are named in one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from sim.scenario import read_scenario

from .helpers import SCENARIOS


def _map1() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((SCENARIOS / "paper-map1.json").read_text())
    return data


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.json")), ids=lambda p: p.stem)
def test_paper_scenarios_load(path: Path) -> None:
    scenario = read_scenario(path)
    raw = json.loads(path.read_text())
    assert len(scenario.boxes) + len(scenario.cylinders) + len(scenario.spheres) == len(raw.get("obstacles", []))
    assert scenario.spawn_enu_m == (raw["start"][0], raw["start"][1], raw["bounds"]["min"][2])


def test_obstacles_keep_their_scenario_index() -> None:
    scenario = read_scenario(SCENARIOS / "paper-dynamic.json")
    indices = sorted(s.index for s in (*scenario.boxes, *scenario.cylinders, *scenario.spheres))
    assert indices == list(range(9))
    assert [d.id for d in scenario.dynamic] == ["dyn-1", "dyn-2"]


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.update(format="x"), "format"),
        (lambda d: d["vehicle"].update(max_speed_mps=-1), "vehicle.max_speed_mps"),
        (lambda d: d["vehicle"].update(max_pitch_deg=95), "vehicle.max_pitch_deg"),
        (lambda d: d["vehicle"].update(bogus=1), "vehicle"),
        (lambda d: d["bounds"].update(max=[1, 1]), "bounds.max"),
        (lambda d: d.update(start=[2, 2, 99]), "start[2]"),
        (lambda d: d["obstacles"][1].update(type="cone"), "obstacles[1].type"),
        (lambda d: d["obstacles"][0].update(max=[0, 0, 0]), "obstacles[0].max[0]"),
        (lambda d: d["home"].update(lat_deg=100), "home.lat_deg"),
        (lambda d: d.update(extra=1), "scenario"),
        (lambda d: d.pop("home"), "scenario"),
    ],
)
def test_bad_fields_are_named(mutate: Any, field: str) -> None:
    data = _map1()
    mutate(data)
    with pytest.raises(ValueError) as error:
        read_scenario(data)
    message = str(error.value)
    assert message.startswith(field + ":"), message
    assert "\n" not in message


def test_bad_dynamic_obstacle_named() -> None:
    data = json.loads((SCENARIOS / "paper-dynamic.json").read_text())
    data["dynamic_obstacles"][1]["motion"]["speed_mps"] = [2, 1]
    with pytest.raises(ValueError, match=r"^dynamic_obstacles\[1\]\.motion\.speed_mps:"):
        read_scenario(data)


def test_unreadable_and_invalid_json(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^scenario: cannot read"):
        read_scenario(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": NaN}')
    with pytest.raises(ValueError, match=r"^scenario: non-finite"):
        read_scenario(bad)
