"""``msf-gcs sim``: one-line errors with exit 2 for bad input, a timed run with a flight log, clean SIGTERM."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from msf_gcs.cli import main

from .helpers import SCENARIOS, Client, free_udp_port

MAP1 = str(SCENARIOS / "paper-map1.json")


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--scenario", "/nonexistent.json"], "scenario"),
        (["--scenario", MAP1, "--mavlink", "serial:/dev/ttyS0"], "--mavlink"),
        (["--scenario", MAP1, "--mavlink", "udpin:0.0.0.0:99999"], "--mavlink"),
        (["--scenario", MAP1, "--mavlink", "udpin:0.0.0.0:5000?key=xyz"], "--mavlink"),
        (["--scenario", MAP1, "--speedup", "0"], "--speedup"),
        (["--scenario", MAP1, "--speedup", "fast"], "--speedup"),
        (["--scenario", MAP1, "--duration-s", "-3"], "--duration-s"),
        (["--scenario", MAP1, "--log", "/nonexistent-dir/flight.jsonl"], "--log"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_field(
    argv: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("msf-gcs: error: ") and field in err


def test_bad_scenario_field_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = json.loads(Path(MAP1).read_text())
    data["vehicle"]["max_accel_mps2"] = 0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["sim", "--scenario", str(bad)]) == 2
    assert "vehicle.max_accel_mps2" in capsys.readouterr().err


@pytest.mark.timeout(60)
def test_timed_run_writes_a_flight_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "flight.jsonl"
    port = free_udp_port()
    args = ["sim", "--scenario", MAP1, "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup", "50"]
    assert main([*args, "--duration-s", "3", "--log", str(log)]) == 0
    out = capsys.readouterr().out
    assert f"MAVLink on udpout:127.0.0.1:{port}" in out and "stopped at t=3.00 s" in out
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len([r for r in records if "pos_enu_m" in r]) == 30


@pytest.mark.timeout(60)
def test_sigterm_stops_cleanly_and_the_vehicle_is_reachable() -> None:
    port = free_udp_port()
    command = [
        str(Path(sys.executable).parent / "msf-gcs"),
        "sim",
        "--scenario",
        MAP1,
        "--mavlink",
        f"udpout:127.0.0.1:{port}",
    ]
    client = Client(port)
    process = subprocess.Popen([*command, "--speedup", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        heartbeat = client.recv("HEARTBEAT", timeout_s=20)
        assert (heartbeat.get_srcSystem(), heartbeat.get_srcComponent()) == (1, 1)
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=20)
    finally:
        client.close()
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, err
    assert "Traceback" not in err and "stopped at t=" in out


def test_address_in_use_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        assert main(["sim", "--scenario", MAP1, "--mavlink", f"udpin:127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--mavlink" in err
