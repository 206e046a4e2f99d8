"""MAVProxy 1.8.75, fed on stdin, loads a WPL mission into the simulator and lists it back unchanged; it sees a
PX4 quadrotor (HEARTBEAT type 2, autopilot 12, PX4 mode names) and no fence breach."""

from __future__ import annotations

import queue
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sim.frames import Frames

from .helpers import RunningSim, free_udp_port, scenario

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


class _Lines:
    """MAVProxy's output, line by line, from a reader thread."""

    def __init__(self, process: subprocess.Popen[str]) -> None:
        self.queue: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        assert process.stdout is not None
        stdout = process.stdout
        self._thread = threading.Thread(target=lambda: [self.queue.put(line) for line in stdout], daemon=True)
        self._thread.start()

    def wait_for(self, pattern: str, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.queue.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            if re.search(pattern, line):
                return line
        raise TimeoutError(f"MAVProxy never printed {pattern!r}; last lines: {self.seen[-10:]}")


@pytest.mark.timeout(90)
@pytest.mark.skipif(not MAVPROXY.exists(), reason="mavproxy.py not installed in this environment")
def test_mavproxy_loads_and_lists_a_wpl_mission(tmp_path: Path) -> None:
    sc = scenario("paper-map1")
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    points = [(2.0, 2.0, 3.0), (3.0, 2.0, 3.2), (4.0, 2.2, 3.4), (5.0, 2.6, 3.5)]
    home_lat, home_lon, home_alt = frames.home_geodetic()
    # item 0 is home (frame 0, AMSL, on the ground), as QGroundControl and MAVProxy write WPL files
    rows = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{home_lat:.7f}\t{home_lon:.7f}\t{home_alt:.6f}\t1"]
    expected = [(16, 0, round(home_lat * 1e7), round(home_lon * 1e7), home_alt)]
    for seq, (x, y, z) in enumerate(points, start=1):
        lat, lon, _ = frames.enu_to_geodetic((x, y, 0.0))
        rows.append(f"{seq}\t0\t3\t16\t0\t0.5\t0\t0\t{lat:.7f}\t{lon:.7f}\t{z:.6f}\t1")
        expected.append((16, 3, round(lat * 1e7), round(lon * 1e7), z))
    mission = tmp_path / "mission.txt"
    mission.write_text("\n".join(rows) + "\n")
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], 2.0) as sim:
        process = subprocess.Popen(
            [sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{port}", f"--state-basedir={tmp_path}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
        )  # fmt: skip
        assert process.stdin is not None
        lines = _Lines(process)
        try:
            lines.wait_for(r"Detected vehicle 1:1")
            lines.wait_for(r"Mode LOITER")  # PX4's AUTO_LOITER (Hold), decoded with MAVProxy's PX4 mode table
            process.stdin.write(f"wp load {mission}\n")
            process.stdin.flush()
            lines.wait_for(r"MISSION_ACK: TYPE_MISSION: ACCEPTED")
            process.stdin.write("wp list\n")
            process.stdin.flush()
            listed = []
            while len(listed) < len(expected):
                line = lines.wait_for(r"^\d+ \d+ -?\d+\.\d+ -?\d+\.\d+ ")
                command, frame, lat, lon, alt = line.split()[:5]
                listed.append((int(command), int(frame), round(float(lat) * 1e7), round(float(lon) * 1e7), float(alt)))
            assert listed == [(c, f, la, lo, pytest.approx(z, abs=1e-3)) for c, f, la, lo, z in expected]
            process.stdin.write("status HEARTBEAT\n")
            process.stdin.flush()
            heartbeat = lines.wait_for(r"HEARTBEAT \{")
            assert "type : 2," in heartbeat and "autopilot : 12," in heartbeat
        finally:
            try:
                process.stdin.write("exit\n")
                process.stdin.close()
            except OSError:
                pass  # it may already have gone
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.terminate()
                try:
                    process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    process.kill()  # our own child, by its handle
                    process.wait(timeout=5)
            if process.stdout is not None:
                process.stdout.close()
        assert len(sim.autopilot.protocol.items) == len(expected)
    output = "".join(lines.seen)
    assert "fence breach" not in output.lower() and "Geofence" not in output
