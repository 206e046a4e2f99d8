"""Exports: the .plan and WPL files, read back by pymavlink's mavwp (MAVSDK's importer is in test_mavsdk.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from pymavlink import mavwp

from tests.vehicle_link.plans import PLAN_300
from vehicle_link.export import fence_polygon_deg, to_qgc_plan, to_qgc_plan_text, to_wpl_text
from vehicle_link.plan_file import load_plan
from vehicle_link.plan_mission import plan_to_mission


def test_wpl_export_loads_in_pymavlink_mavwp(tmp_path: Path) -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan)
    path = tmp_path / "mission.waypoints"
    path.write_text(to_wpl_text(items))
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110" and len(lines) == 302
    assert all(len(line.split("\t")[8].split(".")[1]) >= 8 for line in lines[1:])
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 301
    for item in items:
        wp = loader.wp(item.seq)
        assert (wp.seq, wp.frame, wp.command, wp.autocontinue) == (item.seq, 3, item.command, 1)
        assert (round(wp.x * 1e7), round(wp.y * 1e7)) == (item.x_dege7, item.y_dege7)
        assert wp.z == item.z_m and wp.param2 == item.param2
        assert math.isnan(wp.param4) == math.isnan(item.param4)
    assert [loader.wp(i).current for i in range(3)] == [1, 0, 0]


def test_qgc_plan_export_structure() -> None:
    plan = load_plan(PLAN_300)
    items = plan_to_mission(plan)
    data = json.loads(to_qgc_plan_text(plan, items))
    assert data == json.loads(json.dumps(to_qgc_plan(plan, items)))
    assert (data["fileType"], data["version"], data["mission"]["version"]) == ("Plan", 1, 2)
    assert data["geoFence"]["version"] == 2 and data["rallyPoints"]["version"] == 2
    entries = data["mission"]["items"]
    assert len(entries) == 301 and [e["command"] for e in entries].count(16) == 299
    for entry, item in zip(entries, items, strict=True):
        params = entry["params"]
        assert round(params[4] * 1e7) == item.x_dege7 and round(params[5] * 1e7) == item.y_dege7
        assert params[6] == item.z_m and entry["frame"] == 3 and entry["autoContinue"] is True
        assert (params[3] is None) == math.isnan(item.param4)  # NaN yaw as null, as QGroundControl writes it
    polygon = data["geoFence"]["polygons"][0]
    assert polygon["inclusion"] is True and len(polygon["polygon"]) == 4
    corners = fence_polygon_deg(plan)
    assert corners[0] == (pytest.approx(plan.home.lat_deg, abs=1e-9), pytest.approx(plan.home.lon_deg, abs=1e-9))
    assert corners[2][0] > corners[0][0] and corners[2][1] > corners[0][1]
