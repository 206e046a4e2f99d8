"""``msf-gcs fly`` end to end: the ground loop against the simulator over loopback UDP while a MAVSDK client
watches on a second link, and the command's one-line error exits."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

from msf_gcs.cli import main as msf_gcs
from msf_gcs.flight import FlightConfig, FlightController, FlightLoop, FlightPlan, flight_summary, make_avoider
from msf_gcs.plan_file import plan_to_dict, write_plan
from planners import load_scenario, plan
from tests.sim.helpers import RunningSim, free_udp_port
from vehicle_link import MavutilTransport

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SPEEDUP = 3.0


@pytest.fixture(scope="module")
def paper_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = load_scenario(SCENARIOS / "paper-dynamic.json")
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    write_plan(out, plan_to_dict(plan(scenario), scenario, {}))
    return out


async def _watch(port: int, modes: list[Any], stop: asyncio.Event) -> None:
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        drone = await mavsdk.first_autopilot(timeout_s=10.0)
        assert drone is not None
        telemetry = TelemetryAsync(drone)

        async def follow() -> None:
            async for mode in telemetry.subscribe_flight_mode():
                if not modes or modes[-1] != mode:
                    modes.append(mode)

        task = asyncio.ensure_future(follow())
        await stop.wait()
        task.cancel()
        await asyncio.gather(task, return_exceptions=True)
    finally:
        mavsdk.destroy()


async def _fly(plan_file: Path, ground_port: int, watch_port: int) -> tuple[Any, dict[str, Any], list[Any]]:
    flight_plan = FlightPlan.from_file(plan_file)
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), FlightConfig(connect_timeout_s=20))
    config = controller.config
    transport = MavutilTransport(
        f"udpout:127.0.0.1:{ground_port}", system_id=config.system_id, component_id=config.component_id
    )
    loop = FlightLoop(transport, controller)
    modes: list[Any] = []
    stop = asyncio.Event()
    watcher = asyncio.ensure_future(_watch(watch_port, modes, stop))
    await loop.start()
    outcome = await loop.wait(timeout_s=120.0)
    stop.set()
    await asyncio.wait_for(watcher, 10.0)
    return outcome, flight_summary(controller), modes


def test_fly_over_udp_with_mavsdk_watching(paper_plan: Path, tmp_path: Path) -> None:
    watch_port = free_udp_port()
    log = tmp_path / "sim.jsonl"
    sim_scenario = __import__("sim").read_scenario(SCENARIOS / "paper-dynamic.json")
    urls = ["udpin:127.0.0.1:0", f"udpout:127.0.0.1:{watch_port}"]
    with RunningSim(sim_scenario, urls, SPEEDUP, log_path=log) as sim:
        ground_port = int(sim.addresses[0].rsplit(":", 1)[1])
        outcome, summary, modes = asyncio.run(_fly(paper_plan, ground_port, watch_port))
    assert outcome.code == 0, outcome
    assert FlightMode.OFFBOARD in modes and FlightMode.LAND in modes  # what MAVSDK saw on its own link
    assert modes.index(FlightMode.OFFBOARD) < modes.index(FlightMode.LAND)
    events = [json.loads(line) for line in log.read_text().splitlines()]
    kinds = [e.get("event") for e in events]
    assert "collision" not in kinds and "failsafe" not in kinds and "limit_clamp" not in kinds
    assert summary["landed_goal_distance_m"] <= 1.0
    assert summary["setpoints"]["count"] > 100


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "msf_gcs", *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_fly_without_a_vehicle_exits_4(paper_plan: Path) -> None:
    port = free_udp_port()  # nobody listens there
    done = _cli("fly", str(paper_plan), "--vehicle", f"udpout:127.0.0.1:{port}", "--timeout-s", "0.5")
    assert done.returncode == 4
    assert done.stderr.strip().splitlines()[-1].startswith("msf-gcs: error: no vehicle")


def test_fly_refuses_a_plan_that_is_not_exact(paper_plan: Path, tmp_path: Path) -> None:
    doc = json.loads(paper_plan.read_text())
    doc["status"] = "no_path"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert msf_gcs(["fly", str(bad), "--vehicle", "udpout:127.0.0.1:9"]) == 3


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--rate-hz", "10"], "--rate-hz"),
        (["--avoider", "magnet"], "--avoider"),
        (["--replan-latency", "-0.1"], "--replan-latency"),
        (["--replan-latency", "nan"], "--replan-latency"),
        (["--vehicle", "carrier-pigeon:1"], "--vehicle"),
    ],
)
def test_fly_invalid_options_exit_2(
    paper_plan: Path, args: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["fly", str(paper_plan), "--vehicle", "udpout:127.0.0.1:9", *args]
    if args[0] == "--vehicle":
        argv = ["fly", str(paper_plan), *args]
    assert msf_gcs(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("msf-gcs: error:") and field in err[0]


def test_fly_unreadable_plan_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "p.json").write_text("{not json")
    assert msf_gcs(["fly", str(tmp_path / "p.json"), "--vehicle", "udpout:127.0.0.1:9"]) == 2
    assert "not JSON" in capsys.readouterr().err
