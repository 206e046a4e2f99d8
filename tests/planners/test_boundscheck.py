"""The world kernels under numba's bounds checking, on obstacles at and beyond every edge of the lattice (issue 13).

With ``NUMBA_BOUNDSCHECK=1`` an index out of range raises ``IndexError`` instead of reading or writing past an
array. Compiling with it costs a fresh compile of every kernel (a temporary ``NUMBA_CACHE_DIR``, so the checked
code never reaches the project's cache), so CI checks the kernels that turn obstacle coordinates into indices (the
clearance field and the broad phase) in a child process; the whole planner suite and the fuzzer run with it
through ``make boundscheck`` and ``benchmarks/planner_fuzz.py --boundscheck`` (see the README).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

_CHILD = r"""
import numpy as np
from planners import load_scenario
from planners.admission import clip_margin_m, clip_obstacles, lattice_shape
from planners.geometry import pack_obstacles
from planners.world_kernels import build_broadphase, clearance_field

edge = [
    {"type": "box", "min": [-1e6, -1e6, -1e6], "max": [1e6, 1e6, 1e6]},
    {"type": "box", "min": [10, 10, 5], "max": [10, 10, 5]},
    {"type": "box", "min": [-3, 4, 1], "max": [0, 5, 2]},
    {"type": "sphere", "center": [10, 0, 0], "radius": 0.0},
    {"type": "sphere", "center": [999000, -999000, 0], "radius": 1000.0},
    {"type": "cylinder", "center": [-0.4, 10.4], "radius": 1e6, "z_min": -1e6, "z_max": 1e6},
    {"type": "cylinder", "center": [5, 5], "radius": 0.0, "z_min": 5, "z_max": 5},
]
doc = {"format": "msf-scenario/1", "bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [0, 0, 0],
       "goal": [1, 1, 1], "home": {"lat_deg": 47.0, "lon_deg": 8.0}, "vehicle": {"radius_m": 0.0,
       "safety_margin_m": 0.0}}
checked = 0
for raw in ([], *([o] for o in edge), edge):
    s = load_scenario({**doc, "obstacles": raw})
    low, high = np.array(s.bounds.min_enu_m, float), np.array(s.bounds.max_enu_m, float)
    for res in (0.3, 1.0, 10.0):
        for offset in (0.0, 0.5):
            shape = lattice_shape(low, high, res, offset)
            origin = low + offset * res
            m = clip_margin_m(s, res)
            for obstacles in (clip_obstacles(s.obstacles, low - m, high + m), s.obstacles):
                kinds, params, aabbs = pack_obstacles(obstacles)
                clearance_field(origin, res, shape, kinds, params, aabbs, 2.0)
                build_broadphase(origin, res, np.maximum(shape - 1, 1), aabbs, 0.5)
                checked += 1
from numba import njit

@njit
def past_the_end(a, i):
    return a[i]

try:
    past_the_end(np.zeros(3), 3)
    print("boundscheck off")
except IndexError:
    print("checked", checked)
"""


def test_world_kernels_stay_in_range_under_numba_boundscheck() -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(REPO)}
        run = subprocess.run(
            [sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=240, env=env, cwd=REPO, check=False
        )
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.split() == ["checked", "108"]
