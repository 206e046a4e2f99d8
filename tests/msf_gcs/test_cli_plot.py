"""``msf-gcs plot``: a plan file's stages, with a simulator log's track, to a picture; bad inputs exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from msf_gcs.cli import main

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plot") / "plan.json"
    assert main(["plan", str(REPO / "scenarios" / "paper-map1.json"), "--out", str(out)]) == 0
    return out


def test_plot_with_a_flight_log(plan_file: Path, tmp_path: Path) -> None:
    path = json.loads(plan_file.read_text())["path_enu_m"]
    log = tmp_path / "flight.jsonl"
    lines = [json.dumps({"t": i * 0.1, "pos_enu_m": p, "mode": "MISSION"}) for i, p in enumerate(path)]
    lines.insert(3, json.dumps({"t": 0.25, "event": "mode", "to": "MISSION"}))  # events carry no position
    log.write_text("\n".join(lines) + "\n")
    png = tmp_path / "track.png"
    assert main(["plot", str(plan_file), "--flight", str(log), "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 20_000


def test_plot_errors_name_the_input(plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = str(tmp_path / "x.png")
    assert main(["plot", str(tmp_path / "missing.json"), "--out", png]) == 2
    assert "plan: cannot read" in capsys.readouterr().err
    not_plan = tmp_path / "scenario.json"
    not_plan.write_text((REPO / "scenarios" / "paper-map1.json").read_text())
    assert main(["plot", str(not_plan), "--out", png]) == 2
    assert "not an msf-plan/1 file" in capsys.readouterr().err
    empty = tmp_path / "empty.jsonl"
    empty.write_text('{"t": 0, "event": "boot"}\n')
    assert main(["plot", str(plan_file), "--flight", str(empty), "--out", png]) == 2
    assert "--flight" in capsys.readouterr().err
