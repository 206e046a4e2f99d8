"""Step time of the APF avoider (``planners.apf.step``) with N moving tracks (run manually, under ``nice``).

    nice -n 10 .venv/bin/python -m benchmarks.apf_step                    # 50 tracks, paper-map4, 1200 steps
    nice -n 10 .venv/bin/python -m benchmarks.apf_step --tracks 10 --steps 600
    nice -n 10 .venv/bin/python -m benchmarks.apf_step --set turn_grow=1.0 --set shield_latest=1   # ApfParams

The vehicle follows each command exactly along the global path of ``paper-map4`` (500 static obstacles) through
N tracks on random straight lines (seeded) at 20 Hz; re-plans are run but not timed; a flight that ends (done,
or hold when its re-plan budget is spent) starts again. Reports the median and
99th percentile of the wall time and of the process CPU time per step (on a shared machine the CPU time is the
avoider's own cost; the wall time adds what other processes took).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from planners import load_scenario, plan
from planners.apf import ApfParams, ApfWorld, OwnState, Tracks, initial_state, replanned, step
from planners.apf_replan import replan

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper-map4.json"


def run(
    n_tracks: int, steps: int, seed: int, repulsion: str, overrides: dict[str, float] | None = None
) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    scenario = load_scenario(SCENARIO)
    path = plan(scenario).path_enu_m
    world = ApfWorld.from_scenario(scenario)
    params = ApfParams(repulsion=repulsion, **(overrides or {}))
    rng = np.random.default_rng(seed)
    low, high = np.asarray(scenario.bounds.min_enu_m), np.asarray(scenario.bounds.max_enu_m)
    lift = np.array([0.0, 0.0, 2.0])
    start = rng.uniform(low + lift, high - lift, (n_tracks, 3))
    velocity = rng.normal(0.0, 1.0, (n_tracks, 3)) * [1.0, 1.0, 0.1]
    ids = tuple(f"t{i}" for i in range(n_tracks))
    state = initial_state(path, scenario.vehicle, params)
    p, v = path[0].copy(), np.zeros(3)
    wall, cpu, modes = [], [], {}
    for k in range(steps):
        t = 1.0 + 0.05 * k
        tracks = Tracks(
            ids=ids,
            pos_enu_m=start + velocity * t,
            vel_enu_mps=velocity,
            radius_m=np.full(n_tracks, 0.5),
            t_s=np.full(n_tracks, t),
        )
        c0, w0 = time.process_time_ns(), time.perf_counter_ns()
        result = step(state, OwnState(pos_enu_m=p, vel_enu_mps=v, t_s=t), tracks, world, params, t)
        wall.append(time.perf_counter_ns() - w0)
        cpu.append(time.process_time_ns() - c0)
        state, v = result.state, result.command.vel_enu_mps
        p = p + v * 0.05
        modes[state.mode.value] = modes.get(state.mode.value, 0) + 1
        if result.replan is not None:
            state, _ = replanned(state, replan(scenario, result.replan), t, params)
        if state.mode.value in ("done", "hold"):  # time the flying steps: start the flight again
            state, p, v = initial_state(path, scenario.vehicle, params), path[0].copy(), np.zeros(3)
    return np.array(wall) / 1e6, np.array(cpu) / 1e6, modes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", type=int, default=50)
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repulsion", default="velocity", choices=["velocity", "position", "none"])
    parser.add_argument("--set", action="append", default=[], metavar="NAME=NUMBER", help="an ApfParams field")
    args = parser.parse_args()
    overrides: dict[str, float] = {}
    for item in args.set:
        name, _, value = item.partition("=")
        default = getattr(ApfParams(), name)
        overrides[name] = (value.lower() in ("1", "true")) if isinstance(default, bool) else type(default)(value)
    run(args.tracks, 40, args.seed, args.repulsion, overrides)  # warm-up: numba kernels load from their cache
    wall, cpu, modes = run(args.tracks, args.steps, args.seed, args.repulsion, overrides)
    print(
        f"apf step, {args.tracks} tracks, {args.steps} steps: wall median {np.median(wall):.3f} ms, "
        f"p99 {np.percentile(wall, 99):.3f} ms; cpu median {np.median(cpu):.3f} ms, p99 {np.percentile(cpu, 99):.3f} ms"
    )
    print("modes:", ", ".join(f"{k} {v}" for k, v in sorted(modes.items())))


if __name__ == "__main__":
    main()
