"""Where the first plan of a fresh checkout spends its compile time: every numba function compiled, with its time.

Run from the repository root: ``.venv/bin/python -m benchmarks.compile_profile [--scenario S] [--runs 3]``. Each
run is a child process with an empty temporary ``NUMBA_CACHE_DIR`` (a fresh checkout) that plans ``S`` once with
``msf-mtpo`` while numba's event API (``numba.core.event``) records every ``numba:compile`` event (one per function
and signature; nested: a callee compiles inside its caller's event) and the time under LLVM's lock. The table lists
per function the inclusive and the exclusive time (less the nested compiles), median over the runs, and the
child's wall and CPU time of the first plan. Compile times are the compiling thread's CPU time
(``time.thread_time``), which a busy machine inflates less than wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from numba.core import event
t1 = time.perf_counter()
from planners import load_scenario, plan
t2, c2 = time.perf_counter(), time.process_time()
stack, rows, llvm = [], [], [0.0]

class Compile(event.Listener):
    def on_start(self, ev):
        stack.append([time.thread_time(), 0.0])
    def on_end(self, ev):
        begun, nested = stack.pop()
        spent = time.thread_time() - begun
        if stack:
            stack[-1][1] += spent
        d = ev.data["dispatcher"]
        py = d.py_func
        rows.append({"name": f"{py.__module__}.{py.__qualname__}", "sig": str(ev.data["args"]),
                     "inclusive_s": spent, "exclusive_s": spent - nested})

class Llvm(event.Listener):
    def on_start(self, ev):
        self.t = time.thread_time()
    def on_end(self, ev):
        llvm[0] += time.thread_time() - self.t

with event.install_listener("numba:compile", Compile()), event.install_listener("numba:llvm_lock", Llvm()):
    t3, c3 = time.perf_counter(), time.process_time()
    result = plan(load_scenario(sys.argv[1]), "msf-mtpo")
    t4, c4 = time.perf_counter(), time.process_time()
print(json.dumps({"import_s": t2 - t1, "first_plan_s": t4 - t3, "first_plan_cpu_s": c4 - c3, "llvm_s": llvm[0],
                  "status": result.status.value, "rows": rows}))
"""


def child(scenario: Path, cwd: Path) -> dict[str, Any]:
    """One fresh-cache child: its figures, and its CPU time by ``getrusage(RUSAGE_CHILDREN)``."""
    with tempfile.TemporaryDirectory(prefix="msf-gcs-numba-") as cache_dir:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", _CHILD, str(scenario)], cwd=cwd, env=env,
                              capture_output=True, text=True, check=False)  # fmt: skip
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"child failed: {done.stderr.strip()[-2000:]}")
    figures: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    figures["process_s"] = wall
    figures["process_cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "paper-map4.json")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--cwd", type=Path, default=REPO, help="checkout whose planners to import (default: this)")
    parser.add_argument("--json", type=Path, help="write the runs here")
    args = parser.parse_args()
    runs = [child(args.scenario.resolve(), args.cwd.resolve()) for _ in range(args.runs)]
    per: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for run in runs:
        for row in run["rows"]:
            per.setdefault((row["name"], row["sig"]), []).append((row["inclusive_s"], row["exclusive_s"]))
    table = sorted(
        ((statistics.median(t[1] for t in v), statistics.median(t[0] for t in v), k) for k, v in per.items()),
        reverse=True,
    )
    print(f"{'exclusive s':>11} {'inclusive s':>11}  function [signature]")
    for exc, inc, (name, sig) in table:
        print(f"{exc:11.3f} {inc:11.3f}  {name} {sig[:150]}")
    med = {k: statistics.median(r[k] for r in runs) for k in ("first_plan_s", "first_plan_cpu_s", "llvm_s",
                                                                "process_s", "process_cpu_s", "import_s")}  # fmt: skip
    print(f"{len(table)} compiles (function, signature); sum of exclusive {sum(t[0] for t in table):.2f} s")
    print("medians of", len(runs), "runs:", ", ".join(f"{k} {v:.2f}" for k, v in med.items()))
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()
