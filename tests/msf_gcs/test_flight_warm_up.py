"""After ``planners.apf_kernels.warm_up`` and ``msf_gcs.flight.avoiders.warm_replans`` (what ``msf-gcs fly`` and the
service call before a flight) a flight loads
no more numba kernels: a kernel loaded or compiled in the middle of a flight holds the interpreter lock (a compile
for seconds) while setpoints and heartbeats wait. Run in a child process, where nothing is loaded yet."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "avoid-suite-100"

_CHILD = r"""
import json, sys
from pathlib import Path
from numba.core.registry import CPUDispatcher
from msf_gcs.avoidbench.episode import run_episode
from planners import load_scenario, plan
from planners.apf_kernels import warm_up
from msf_gcs.flight.avoiders import warm_replans

def loaded():
    out = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("planners"):
            for value in list(vars(module).values()):
                if isinstance(value, CPUDispatcher):
                    out[f"{value.py_func.__module__}.{value.py_func.__qualname__}"] = len(value.overloads)
    return out

suite = Path(sys.argv[1])
manifest = json.loads((suite / "manifest.json").read_text())
episodes = [e for e in manifest["episodes"] if e["tier"] in sys.argv[2].split(",")][: int(sys.argv[3])]
warm_up()
warm_replans()  # what the avoider calls when it is made (re-plans in this process)
for entry in episodes:  # the episodes' own plans (and so the planner's kernels) before the count: fly's input
    plan(load_scenario(suite / entry["file"]))
before = loaded()
rows = [run_episode(suite, entry, manifest, "apf").row for entry in episodes]
after = loaded()
print(json.dumps({
    "new": {k: after[k] - before.get(k, 0) for k in after if after[k] > before.get(k, 0)},
    "shield": sum(r["shield"] for r in rows),
    "replans": sum(r["replans"] for r in rows),
}))
"""


def test_a_flight_after_the_warm_up_loads_no_kernel() -> None:
    # dense and cluttered tiers: the shield's static, dynamic and path-following rollouts and re-plans all run
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(FIXTURE), "T3,T5", "4"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["shield"] > 0 and report["replans"] > 0, report  # the episodes exercised what is checked
    assert report["new"] == {}, f"loaded during the flights, after the warm-up: {report['new']}"
