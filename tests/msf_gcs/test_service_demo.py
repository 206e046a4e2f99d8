"""``make demo``: the service end to end (simulator + service in process, plan through REST, fly, files in out/)."""

from __future__ import annotations

import json
from pathlib import Path

from msf_gcs.cli import main

REPO = Path(__file__).resolve().parents[2]


def test_service_demo_plans_flies_and_writes_its_files(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["demo", "--out", str(tmp_path), "--speedup", "10"]) == 0
    out = capsys.readouterr().out
    assert "/view/flights/" in out and "flight landed" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert (summary["plan_status"], summary["flight_state"]) == ("exact", "landed")
    assert summary["offboard_apf"].startswith("501")
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["format"] == "msf-plan/1" and plan["id"] == summary["plan_id"]
    assert len(json.loads((tmp_path / "track.json").read_text())["points"]) == summary["track_points"] > 10
    assert (tmp_path / "flight.jsonl").stat().st_size > 1000
    for picture in ("plan.png", "flight.png"):
        assert (tmp_path / picture).stat().st_size > 20_000
