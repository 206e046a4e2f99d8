"""``make demo``: the service end to end (simulator + service in process, plan through REST, fly it in mission mode
and in offboard-apf mode, files in out/)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from msf_gcs.cli import main
from msf_gcs.sim_log import flight_truth, path_between, read_sim_log

REPO = Path(__file__).resolve().parents[2]


def test_service_demo_plans_flies_both_modes_and_writes_its_files(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["demo", "--out", str(tmp_path), "--speedup", "5"]) == 0
    out = capsys.readouterr().out
    assert out.count("/view/flights/") == 2 and out.count("flight landed") == 2
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["plan_status"] == "exact"
    rows = {row["mode"]: row for row in summary["flights"]}
    assert set(rows) == {"mission", "offboard-apf"}
    for mode, row in rows.items():
        assert row["state"] == "landed", row
        assert row["landed_from_goal_m"] <= 1.0 and row["failsafes"] == row["limit_clamps"] == 0
        assert row["track_points"] > 10
        assert 0.9 * summary["plan_length_m"] < row["path_flown_m"] < 1.3 * summary["plan_length_m"]
        record = json.loads((tmp_path / f"flight-{mode}.json").read_text())
        assert record["flight"]["mode"] == mode and len(record["track"]) == row["track_points"]
        assert [e["payload"]["state"] for e in record["events"] if e["kind"] == "flight.state"][-1] == "landed"
        assert (tmp_path / f"flight-{mode}.png").stat().st_size > 20_000
        truth = flight_truth(read_sim_log(tmp_path / f"sim-{mode}.jsonl"))
        assert set(truth.movers_enu_m) == {"dyn-1", "dyn-2"}
    # the mission is flown open loop: whether a mover crosses it depends on the timing; the avoider must not collide
    assert rows["offboard-apf"]["collisions"] == 0 and rows["offboard-apf"]["min_dynamic_m"] > 0.0
    assert rows["offboard-apf"]["setpoint_rate_hz"] is not None  # its figure depends on the machine's load
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["format"] == "msf-plan/1" and plan["id"] == summary["plan_id"]
    assert (tmp_path / "plan.png").stat().st_size > 20_000
    assert "| offboard-apf | landed |" in (tmp_path / "summary.md").read_text()


def test_path_between_cuts_the_take_off_climb_and_the_landing_descent() -> None:
    climb = [[0.0, 0.0, z] for z in (0.0, 1.0, 2.0)]
    cruise = [[x, 0.0, 2.0] for x in (1.0, 2.0, 3.0)]
    descent = [[3.0, 0.0, z] for z in (1.0, 0.0)]
    track = np.array(climb + cruise + descent)
    path = path_between(track, (0.0, 0.0, 2.0), (3.0, 0.0, 2.0))
    assert path is not None and len(path) == 4
    assert math.isclose(float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))), 3.0)
    assert path_between(track, (0.0, 0.0, 2.0), (9.0, 0.0, 2.0)) is None  # never reached the goal
