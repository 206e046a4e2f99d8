"""``msf-gcs mission`` against the project's simulator over loopback UDP (production timings on our side)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from msf_gcs.cli import main
from tests.vehicle_link.plans import PLAN_MAP4_REAL
from tests.vehicle_link.relay import free_udp_port
from tests.vehicle_link.sim_helpers import running_sim
from vehicle_link.plan_file import load_plan


@pytest.mark.timeout(60)
def test_cli_uploads_a_real_plan_to_the_simulator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    port = free_udp_port()
    url = f"udpin:127.0.0.1:{port}"
    with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}"], plan_file=PLAN_MAP4_REAL) as sim:
        assert main(["mission", "upload", str(PLAN_MAP4_REAL), "--vehicle", url]) == 0
        out = capsys.readouterr().out
        assert "read back: identical" in out
        target = tmp_path / "back.json"
        assert main(["mission", "download", "--vehicle", url, "--out", str(target)]) == 0
        assert main(["mission", "clear", "--vehicle", url]) == 0
        assert sim.autopilot is not None
    plan = load_plan(PLAN_MAP4_REAL)
    downloaded = json.loads(target.read_text())["items"]
    assert [i["command"] for i in downloaded].count(16) == len(plan.path_enu_m) - 1


@pytest.mark.timeout(60)
def test_cli_signed_link_to_the_simulator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    key, other = "ab" * 32, "cd" * 32
    port = free_udp_port()
    with running_sim(tmp_path, [f"udpout:127.0.0.1:{port}?key={key}"], plan_file=PLAN_MAP4_REAL):
        url = f"udpin:127.0.0.1:{port}"
        assert main(["mission", "upload", str(PLAN_MAP4_REAL), "--vehicle", f"{url}?key={key}"]) == 0
        assert "read back: identical" in capsys.readouterr().out
        assert main(["mission", "clear", "--vehicle", f"{url}?key={other}", "--timeout-s", "1"]) == 1
        assert "no vehicle answered" in capsys.readouterr().err
        assert main(["mission", "clear", "--vehicle", f"{url}?key=12"]) == 2
        assert "key=<64 hex digits>" in capsys.readouterr().err
