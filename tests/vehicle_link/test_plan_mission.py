"""Plan file -> mission items -> ENU: the contract, the round trip and the plan-file validation."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.vehicle_link.plans import PLAN_300, PLAN_MAP4_REAL, make_plan_dict, plan_dict
from vehicle_link.errors import PlanFileError
from vehicle_link.plan_file import Home, load_plan, plan_from_dict
from vehicle_link.plan_mission import (
    MissionOptions,
    enu_to_geodetic,
    geodetic_to_enu,
    mission_to_enu,
    plan_to_mission,
)

# half a degE7 step, in metres, at the equator (the worst case for longitude)
_QUANTUM_M = 0.5e-7 * math.pi / 180.0 * 6_378_137.0 * 1.01


def test_mission_contract_for_a_300_point_plan() -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan)
    commands = [item.command for item in items]
    assert commands[0] == 22 and commands[1] == 178
    assert commands.count(22) == 1 and commands.count(16) == 299 and len(items) == 301
    assert [item.seq for item in items] == list(range(301))
    assert all(item.frame == 3 and item.autocontinue == 1 for item in items)
    waypoints = [item for item in items if item.command == 16]
    assert [w.z_m for w in waypoints] == [p[2] for p in plan.path_enu_m[1:]]
    assert items[0].z_m == plan.path_enu_m[0][2]
    assert all(w.param1 == 0.0 and w.param2 == pytest.approx(0.2) and w.param3 == 0.0 for w in waypoints)
    assert items[1].param2 == plan.vehicle.cruise_speed_mps


def test_lat_lon_come_from_pymap3d_rounded_to_dege7() -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan, MissionOptions(speed_item=False))
    for item, point in zip(items, plan.path_enu_m, strict=True):
        lat, lon, _ = enu_to_geodetic(point[0], point[1], point[2], plan.home)
        assert (item.x_dege7, item.y_dege7) == (round(lat * 1e7), round(lon * 1e7))


def test_mission_round_trip_is_exact_to_quantisation() -> None:
    plan = load_plan(PLAN_300)
    points = mission_to_enu(plan_to_mission(plan), plan.home)
    assert len(points) == 300
    for got, want in zip(points, plan.path_enu_m, strict=True):
        assert abs(got[0] - want[0]) <= _QUANTUM_M and abs(got[1] - want[1]) <= _QUANTUM_M
        assert got[2] == want[2]


@settings(max_examples=200, deadline=None)
@given(
    lat0=st.floats(-80, 80),
    lon0=st.floats(-179, 179),
    east=st.floats(-5000, 5000),
    north=st.floats(-5000, 5000),
    up=st.floats(-100, 500),
)
def test_frame_round_trip_property(lat0: float, lon0: float, east: float, north: float, up: float) -> None:
    home = Home(lat_deg=lat0, lon_deg=lon0, alt_amsl_m=100.0)
    lat, lon, alt = enu_to_geodetic(east, north, up, home)
    back = geodetic_to_enu(round(lat * 1e7) / 1e7, round(lon * 1e7) / 1e7, alt, home)
    assert abs(back[0] - east) <= _QUANTUM_M and abs(back[1] - north) <= _QUANTUM_M


def test_options_land_and_no_speed_item() -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan, MissionOptions(speed_item=False, land_at_end=True, acceptance_radius_m=1.5))
    assert [i.command for i in items].count(178) == 0
    assert items[-1].command == 21 and items[-1].z_m == 0.0
    assert items[1].command == 16 and items[1].param2 == 1.5
    assert mission_to_enu(items, plan.home)[-1][2] == 0.0
    with pytest.raises(ValueError, match="acceptance_radius_m"):
        MissionOptions(acceptance_radius_m=0.0)


def _mutate(data: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    obj: Any = data
    for key in parents:
        obj = obj[int(key)] if isinstance(obj, list) else obj[key]
    if value is _DELETE:
        del obj[last]
    elif isinstance(obj, list):
        obj[int(last)] = value
    else:
        obj[last] = value


_DELETE = object()


@pytest.mark.parametrize(
    ("dotted", "value", "message"),
    [
        ("format", "msf-plan/2", "format: must be 'msf-plan/1'"),
        ("home", _DELETE, "home: missing"),
        ("home.lat_deg", 95.0, "home.lat_deg: must be in"),
        ("home.lon_deg", "8.5", "home.lon_deg: must be a finite number"),
        ("vehicle.cruise_speed_mps", 0, "vehicle.cruise_speed_mps"),
        ("vehicle.radius_m", _DELETE, "vehicle.radius_m: missing"),
        ("path_enu_m", [], "path_enu_m: empty"),
        ("path_enu_m", _DELETE, "path_enu_m: missing"),
        ("path_enu_m.2", [1, 2], "path_enu_m[2]: must be a list"),
        ("path_enu_m.3", [1, 2, None], "path_enu_m[3][2]: must be a finite number"),
        ("scenario.bounds", _DELETE, "scenario.bounds: missing"),
        ("scenario", "x", "scenario: must be a JSON object"),
        ("planner", 3, "planner: must be a JSON string"),
        ("violations", "none", "violations: must be a list of strings"),
    ],
)
def test_plan_file_errors_name_the_field(dotted: str, value: Any, message: str) -> None:
    data = plan_dict()
    _mutate(data, dotted, value)
    with pytest.raises(PlanFileError) as info:
        plan_from_dict(data)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_plan_file_unreadable_or_not_json(tmp_path: Path) -> None:
    with pytest.raises(PlanFileError, match="cannot read"):
        load_plan(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{nope")
    with pytest.raises(PlanFileError, match="not JSON"):
        load_plan(bad)
    with pytest.raises(PlanFileError, match="must be a JSON object"):
        plan_from_dict([1, 2])


def test_fixtures_come_from_the_generator() -> None:
    assert plan_dict(PLAN_300) == make_plan_dict(300)
    assert plan_dict() == make_plan_dict(6)


def test_a_plan_written_by_msf_gcs_plan_converts_and_round_trips() -> None:
    plan = load_plan(PLAN_MAP4_REAL)
    assert plan.status == "exact" and plan.scenario_name == "paper-map4" and len(plan.path_enu_m) >= 2
    items = plan_to_mission(plan)
    assert [i.command for i in items].count(16) == len(plan.path_enu_m) - 1
    for got, want in zip(mission_to_enu(items, plan.home), plan.path_enu_m, strict=True):
        assert abs(got[0] - want[0]) <= _QUANTUM_M and abs(got[1] - want[1]) <= _QUANTUM_M and got[2] == want[2]
