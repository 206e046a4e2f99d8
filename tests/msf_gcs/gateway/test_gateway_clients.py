"""Clients nobody here wrote, through the gateway: MAVSDK-Python 4.1 (udpin) and MAVProxy (tcpin, stdin-driven)."""

from __future__ import annotations

import asyncio
import math
import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from tests.msf_gcs.gateway.helpers import clearance_report, map4, running, sparse_mission, stored_mission
from vehicle_link import MissionItem

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


def raw_item(item: MissionItem) -> RawItem:
    current = int(item.seq == 0)  # MAVSDK insists on exactly one current item
    return RawItem(item.seq, item.frame, item.command, current, item.autocontinue, item.param1, item.param2,
                   item.param3, item.param4, item.x_dege7, item.y_dege7, item.z_m, 0)  # fmt: skip


def same(a: RawItem, b: RawItem) -> bool:
    floats = zip(
        (a.param1, a.param2, a.param3, a.param4, a.z), (b.param1, b.param2, b.param3, b.param4, b.z), strict=True
    )
    return (a.seq, a.frame, a.command, a.x, a.y, a.mission_type) == (
        b.seq,
        b.frame,
        b.command,
        b.x,
        b.y,
        b.mission_type,
    ) and all((math.isnan(x) and math.isnan(y)) or abs(x - y) <= 1e-6 for x, y in floats)


async def _until(stream: Any, predicate: Any, timeout_s: float = 30.0) -> Any:
    async def wait() -> Any:
        async for value in stream:
            if predicate(value):
                return value
        return None

    return await asyncio.wait_for(wait(), timeout_s)


@pytest.mark.timeout(120)
def test_mavsdk_uploads_its_mission_raw_through_udpin_then_arms_takes_off_and_lands(tmp_path: Path) -> None:
    sparse = sparse_mission(map4())
    items = [raw_item(i) for i in sparse]

    async def main() -> None:
        async with running(tmp_path, gcs_urls=("udpin:127.0.0.1:0",)) as setup:
            mv = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
            try:
                await mv.add_any_connection(f"udpout://127.0.0.1:{setup.port(0)}")
                drone = await mv.first_autopilot(timeout_s=10.0)
                assert drone is not None
                raw, tel, act = MissionRawAsync(drone), TelemetryAsync(drone), ActionAsync(drone)
                texts: list[str] = []

                async def listen() -> None:
                    async for status in tel.subscribe_status_text():
                        texts.append(status.text)

                listener = asyncio.ensure_future(listen())
                started = time.monotonic()
                await raw.upload_mission(items)
                upload_s = time.monotonic() - started
                back = await raw.download_mission()
                assert len(back) == len(items) and all(same(a, b) for a, b in zip(back, items, strict=True))
                stored = await stored_mission(setup.direct_port)
                assert clearance_report(stored, map4()) >= 0.5 and len(stored) > 3 * len(sparse)
                await asyncio.sleep(0.5)
                assert any(t.startswith("msf: 7 wp -> ") for t in texts), texts
                assert upload_s < 2.5  # MAVSDK's own budget; it would have raised otherwise
                await _until(tel.subscribe_health_all_ok(), bool)
                await act.set_takeoff_altitude(3.0)
                await act.arm()
                await act.takeoff()
                await _until(tel.subscribe_position(), lambda p: p.relative_altitude_m > 2.8)
                await act.land()
                await _until(tel.subscribe_armed(), lambda armed: not armed, timeout_s=60)
                listener.cancel()
            finally:
                mv.destroy()
            assert setup.sim.autopilot.state.landed and not setup.sim.autopilot.state.armed
            assert setup.gateway.events == []

    asyncio.run(main())


class _Lines:
    """A process's output line by line, from a reader thread."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.queue: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        assert process.stdout is not None
        stdout = process.stdout
        threading.Thread(target=lambda: [self.queue.put(line) for line in stdout], daemon=True).start()

    def wait_for(self, pattern: str, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.queue.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            if re.search(pattern, line):
                return line
        raise TimeoutError(f"never printed {pattern!r}; last lines: {self.seen[-15:]}")


def wpl(items: list[MissionItem]) -> str:
    rows = ["QGC WPL 110"]
    for i in items:
        params = "\t".join(f"{p:.8f}" if math.isfinite(p) else "0" for p in (i.param1, i.param2, i.param3, i.param4))
        position = f"{i.x_dege7 / 1e7:.7f}\t{i.y_dege7 / 1e7:.7f}\t{i.z_m:.6f}"
        rows.append(f"{i.seq}\t0\t{i.frame}\t{i.command}\t{params}\t{position}\t1")
    return "\n".join(rows) + "\n"


@pytest.mark.timeout(150)
@pytest.mark.skipif(not MAVPROXY.exists(), reason="mavproxy.py not installed in this environment")
def test_mavproxy_loads_a_wpl_mission_lists_parameters_and_changes_mode_through_tcpin(tmp_path: Path) -> None:
    sparse = sparse_mission(map4())
    mission = tmp_path / "sparse.txt"
    mission.write_text(wpl(sparse))

    async def main() -> None:
        async with running(tmp_path, gcs_urls=("tcpin:127.0.0.1:0",)) as setup:
            process = subprocess.Popen(
                [sys.executable, str(MAVPROXY), f"--master=tcp:127.0.0.1:{setup.port(0)}",
                 f"--state-basedir={tmp_path}"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
            )  # fmt: skip
            assert process.stdin is not None
            lines = _Lines(process)

            def command(text: str) -> None:
                assert process.stdin is not None
                process.stdin.write(text + "\n")
                process.stdin.flush()

            try:
                await asyncio.to_thread(lines.wait_for, r"Detected vehicle 1:1")
                command(f"wp load {mission}")
                await asyncio.to_thread(lines.wait_for, r"Sent all 7 waypoints")
                await asyncio.to_thread(lines.wait_for, r"MISSION_ACK: TYPE_MISSION: ACCEPTED|msf: 7 wp -> ")
                command("param fetch")
                await asyncio.to_thread(lines.wait_for, r"Received \d+ parameters")
                command("param show MIS_TAKEOFF_ALT")
                await asyncio.to_thread(lines.wait_for, r"MIS_TAKEOFF_ALT")
                # PX4 AUTO.MISSION (main 4, sub 4), allowed on the ground once a mission is stored. MAVProxy
                # 1.8.75's "mode MISSION" passes pymavlink's PX4 mode tuple where a number is expected ("required
                # argument is not a float", with or without the gateway), so the mode goes by its COMMAND_LONG.
                command("long DO_SET_MODE 1 4 4")
                await asyncio.to_thread(lines.wait_for, r"Mode MISSION", 20)
                stored = await stored_mission(setup.direct_port)
                assert len(stored) > 3 * len(sparse) and clearance_report(stored, map4()) >= 0.5
                await asyncio.sleep(1.5)
                assert setup.sim.autopilot.mode.name == "MISSION"
            finally:
                command("exit")
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
                for pipe in (process.stdin, process.stdout):
                    if pipe is not None:
                        pipe.close()

    asyncio.run(main())
