"""``msf-gcs plan`` and ``msf-gcs validate``: exit codes, one-line errors, the plan file format, the picture."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from msf_gcs import worlds
from msf_gcs.cli import main

REPO = Path(__file__).resolve().parents[2]
MAP1 = str(REPO / "scenarios" / "paper-map1.json")


def test_plan_writes_the_plan_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    assert main(["plan", MAP1, "--out", str(out), "--plot", str(png)]) == 0
    summary = capsys.readouterr().out
    assert "exact" in summary and "turning points" in summary and "clearance" in summary
    doc = json.loads(out.read_text())
    assert doc["format"] == "msf-plan/1"
    for key in ("scenario", "planner", "status", "home", "vehicle", "path_enu_m", "waypoints_enu_m", "stages",
                "metrics", "timing_ms"):  # fmt: skip
        assert key in doc
    assert set(doc["stages"]) == {"search_enu_m", "pruned_enu_m", "smoothed_enu_m"}
    for key in ("length_m", "turning_points", "total_turn_deg", "height_std_m", "min_clearance_m", "expansions"):
        assert key in doc["metrics"]
    assert doc["status"] == "exact" and doc["planner"] == "msf-mtpo"
    assert doc["path_enu_m"][0] == [2.0, 2.0, 3.0] and doc["path_enu_m"][-1] == [19.0, 19.0, 10.0]
    assert doc["scenario"]["format"] == "msf-scenario/1" and doc["home"]["lat_deg"] == pytest.approx(47.397742)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.parametrize("planner", ["astar", "bidir-astar", "astar-greedy"])
def test_plan_with_other_planners_and_options(tmp_path: Path, planner: str) -> None:
    out = tmp_path / "p.json"
    assert main(["plan", MAP1, "--planner", planner, "--neighbourhood", "98", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["planner"] == planner and doc["params"] == {"neighbourhood": 98}


def test_no_path_exits_3(tmp_path: Path) -> None:
    scenario = tmp_path / "enclosed.json"
    scenario.write_text(json.dumps(worlds.enclosed_goal()))
    out = tmp_path / "plan.json"
    assert main(["plan", str(scenario), "--out", str(out)]) == 3
    assert json.loads(out.read_text())["status"] == "no_path"


BAD = [
    ({"resolution_m": -1}, "resolution_m: must be > 0"),
    ({"goal": [100, 1, 1]}, "goal[0]: outside the bounds by 80 m"),
    ({"obstacles": [{"type": "pyramid"}]}, "obstacles[0].type: unknown obstacle type 'pyramid'"),
    ({"vehicle": {"max_speed_mps": "fast"}}, "vehicle.max_speed_mps: must be a number"),
    ({"extra": 1}, "unknown field(s) 'extra'"),
    ({"obstacles": [{"type": "box", "min": [5, 5, 0], "max": [8, 8, 1e308]}]}, "obstacles[0].max[2]: must be at most"),
    ({"resolution_m": 1e-6}, "resolution_m: must be at least 0.001 m"),
    ({"bounds": {"min": [0, 0, 0], "max": [1e12, 1e12, 20]}}, "bounds.max[0]: must be at most 1e+06"),
    (
        {"bounds": {"min": [0, 0, 0], "max": [100_000, 100_000, 100]}, "obstacles": []},
        "resolution_m: lattice 100000x100000x100 = 1.0e+12 nodes (110.0 TB) exceeds the limit of 2.0e+07 nodes",
    ),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_input_exits_2_with_one_line_naming_the_field(tmp_path: Path, change: dict, message: str) -> None:
    doc = json.loads(Path(MAP1).read_text())
    doc.update(change)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    run = subprocess.run(
        [sys.executable, "-m", "msf_gcs", "plan", str(path)], capture_output=True, text=True, timeout=120, check=False
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in run.stderr


def test_missing_file_and_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(tmp_path / "nope.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["plan", MAP1, "--out", str(tmp_path / "no-such-dir" / "p.json")]) == 2
    assert "--out: cannot write" in capsys.readouterr().err


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["plan", MAP1, "--neighbourhood", "7"])
    assert info.value.code == 2
    assert "--neighbourhood" in capsys.readouterr().err


def test_validate(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", MAP1]) == 0
    assert "valid msf-scenario/1 'paper-map1'" in capsys.readouterr().out


def test_nan_in_the_text_exits_2_naming_the_field(tmp_path: Path) -> None:
    text = Path(MAP1).read_text().replace('"start": [', '"start": [2, NaN, ', 1)  # found before the length
    path = tmp_path / "nan.json"
    path.write_text(text)
    for command in ("plan", "validate"):
        run = subprocess.run(
            [sys.executable, "-m", "msf_gcs", command, str(path)], capture_output=True, text=True, timeout=120,
            check=False,
        )  # fmt: skip
        assert run.returncode == 2
        assert run.stderr == "msf-gcs: error: start[1]: NaN is not a finite number\n"


def test_max_lattice_nodes_and_budget_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", MAP1, "--max-lattice-nodes", "100"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("msf-gcs: error: resolution_m: lattice 20x20x") and "limit of 100 nodes" in err
    scenario = tmp_path / "enclosed.json"
    scenario.write_text(json.dumps(worlds.enclosed_goal()))
    out = tmp_path / "plan.json"
    assert main(["plan", str(scenario), "--planner", "astar", "--budget-s", "1e-6", "--out", str(out)]) == 3
    assert "budget_exhausted" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["status"] == "budget_exhausted" and doc["params"] == {}
    with pytest.raises(SystemExit):
        main(["plan", MAP1, "--budget-s", "0"])
    assert "--budget-s: must be in (0, 1e6] seconds" in capsys.readouterr().err
