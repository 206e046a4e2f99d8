"""``msf-gcs mission`` and ``msf-gcs export``: against the test vehicle over loopback UDP, and user errors."""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavwp

from msf_gcs.cli import main
from tests.vehicle_link.fake_vehicle import FakeVehicle
from tests.vehicle_link.plans import PLAN_6, PLAN_300, make_plan_dict, plan_dict
from tests.vehicle_link.relay import LossyRelay, free_udp_port
from vehicle_link.transport import MavutilTransport


@contextmanager
def vehicle_on_udp(loss: float = 0.0, **options: Any) -> Iterator[tuple[str, FakeVehicle]]:
    """A FakeVehicle in its own thread and loop, talking first to the URL it yields; with ``loss`` > 0 through
    the lossy relay (drops, duplicates and reorders both ways)."""
    port = free_udp_port()
    ready, stop = threading.Event(), threading.Event()
    holder: dict[str, FakeVehicle] = {}

    async def serve() -> None:
        async with LossyRelay(("127.0.0.1", port), loss=loss, seed=3) as relay:
            target = relay.vehicle_port if loss > 0 else port
            transport = MavutilTransport(f"udpout:127.0.0.1:{target}", system_id=1, component_id=1)
            async with FakeVehicle(transport, **options) as vehicle:
                holder["vehicle"] = vehicle
                ready.set()
                while not stop.is_set():
                    await asyncio.sleep(0.02)

    thread = threading.Thread(target=asyncio.run, args=(serve(),), daemon=True)
    thread.start()
    assert ready.wait(5)
    try:
        yield f"udpin:127.0.0.1:{port}", holder["vehicle"]
    finally:
        stop.set()
        thread.join(5)


@pytest.mark.timeout(90)
def test_mission_upload_through_a_30_percent_lossy_relay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "plan.json"
    source.write_text(json.dumps(make_plan_dict(40)))
    with vehicle_on_udp(loss=0.3, rerequest_s=0.05) as (url, vehicle):
        assert main(["mission", "upload", str(source), "--vehicle", url]) == 0
        assert len(vehicle.stored) == 41 and vehicle.items_received == 41
    assert "read back: identical" in capsys.readouterr().out


@pytest.mark.timeout(60)
def test_mission_upload_download_clear(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with vehicle_on_udp() as (url, vehicle):
        assert main(["mission", "upload", str(PLAN_300), "--vehicle", url, "--timeout-s", "5"]) == 0
        out = capsys.readouterr().out
        assert "uploaded 301 items to system 1" in out and "read back: identical" in out
        assert len(vehicle.stored) == 301 and vehicle.uploads_completed == 1
        target = tmp_path / "back.json"
        assert main(["mission", "download", "--vehicle", url, "--out", str(target)]) == 0
        document = json.loads(target.read_text())
        assert document["format"] == "msf-mission/1" and len(document["items"]) == 301
        assert [i["command"] for i in document["items"]].count(16) == 299
        assert main(["mission", "clear", "--vehicle", url]) == 0
        assert vehicle.stored == []
        assert main(["mission", "download", "--vehicle", url]) == 0
        assert "downloaded 0 items" in capsys.readouterr().out


@pytest.mark.timeout(60)
def test_mission_upload_rejected_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with vehicle_on_udp(reject_result=4) as (url, _vehicle):
        assert main(["mission", "upload", str(PLAN_6), "--vehicle", url]) == 1
    err = capsys.readouterr().err
    assert "NO_SPACE" in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.timeout(30)
def test_mission_user_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    url = f"udpin:127.0.0.1:{free_udp_port()}"
    assert main(["mission", "upload", str(PLAN_6), "--vehicle", url, "--timeout-s", "0.3"]) == 1
    assert "no vehicle answered within 0.3 s" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "msf-plan/1"}))
    assert main(["mission", "upload", str(bad), "--vehicle", url]) == 2
    assert capsys.readouterr().err.strip() == "msf-gcs: error: scenario: missing"
    assert main(["mission", "clear", "--vehicle", "radio"]) == 2
    assert "unknown connection string" in capsys.readouterr().err
    assert main(["mission", "clear", "--vehicle", url, "--timeout-s", "-1"]) == 2
    with pytest.raises(SystemExit) as info:
        main(["mission", "upload", str(PLAN_6)])
    assert info.value.code == 2


def test_export_wpl_and_qgc_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    wpl = tmp_path / "m.waypoints"
    assert main(["export", str(PLAN_300), "--format", "wpl", "--out", str(wpl)]) == 0
    assert mavwp.MAVWPLoader().load(str(wpl)) == 301
    plan_file = tmp_path / "m.plan"
    assert main(["export", str(PLAN_300), "--format", "qgc-plan", "--out", str(plan_file), "--land"]) == 0
    data = json.loads(plan_file.read_text())
    assert len(data["mission"]["items"]) == 302 and data["mission"]["items"][-1]["command"] == 21
    assert "wrote 302 items" in capsys.readouterr().out


def test_export_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", str(tmp_path / "none.json"), "--format", "wpl", "--out", str(tmp_path / "x")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["export", str(PLAN_6), "--format", "wpl", "--out", str(tmp_path / "no" / "x")]) == 2
    assert "cannot write" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["export", str(PLAN_6), "--format", "kml", "--out", str(tmp_path / "x")])
    assert info.value.code == 2


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("status", "budget_exhausted", "only 'exact' plans are flown"), ("violations", ["pitch 50 deg"], "pitch 50")],
)
def test_unflyable_plans_need_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], field: str, value: object, message: str
) -> None:
    data = plan_dict(PLAN_6)
    data[field] = value
    source = tmp_path / "plan.json"
    source.write_text(json.dumps(data))
    out = tmp_path / "m.waypoints"
    assert main(["export", str(source), "--format", "wpl", "--out", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()
    assert main(["export", str(source), "--format", "wpl", "--out", str(out), "--force"]) == 0
    url = f"udpin:127.0.0.1:{free_udp_port()}"
    assert main(["mission", "upload", str(source), "--vehicle", url]) == 2
