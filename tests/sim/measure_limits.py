"""Measure what MAVSDK sees of the simulator's limits in the MAVSDK acceptance flight (not a test).

Run: ``.venv/bin/python -m tests.sim.measure_limits``. Prints the largest speed, climb/dive angle (in air, level
flight) and yaw rate in the telemetry MAVSDK received, against the scenario's limits.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import replace

from sim.frames import Frames

from .helpers import RunningSim, free_udp_port, scenario
from .test_mavsdk import SPEEDUP, _flight


def main() -> None:
    sc = replace(scenario("paper-map1"), boxes=(), cylinders=(), spheres=())  # as in the test
    frames = Frames(home=sc.home, spawn_enu_m=sc.spawn_enu_m)
    port = free_udp_port()
    with RunningSim(sc, [f"udpout:127.0.0.1:{port}"], SPEEDUP) as sim:
        recorder = asyncio.run(_flight(port, sc, frames, sim))
        sim_s = sim.autopilot.t_s
    speed = max(math.sqrt(n * n + e * e + d * d) for n, e, d, _ in recorder.velocities)
    level = [(n, e, d) for n, e, d, in_air in recorder.velocities if in_air and math.hypot(n, e) + abs(d) > 0.05]
    pitch = max(math.degrees(math.atan2(abs(d), math.hypot(n, e))) for n, e, d in level)
    pairs = zip(recorder.yaws, recorder.yaws[1:], strict=False)
    rate = max(abs((y1 - y0 + 180.0) % 360.0 - 180.0) / ((t1 - t0) * 1e-6) for (t0, y0), (t1, y1) in pairs if t1 > t0)
    limits = sc.limits
    print(
        f"flight: {sim_s:.1f} s simulated, {len(recorder.velocities)} velocity, {len(recorder.yaws)} attitude samples"
    )
    print(f"max speed    {speed:7.3f} m/s  (limit {limits.max_speed_mps:g}, +2 % allowed)")
    print(f"max pitch    {pitch:7.3f} deg  (limit {limits.max_pitch_deg:g}, +2 deg allowed)")
    print(f"max yaw rate {rate:7.3f} dps  (limit {limits.max_yaw_rate_dps:g}, +5 % allowed)")


if __name__ == "__main__":
    main()
