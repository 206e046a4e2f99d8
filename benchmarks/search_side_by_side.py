"""The grid searches and the whole pipeline of this checkout against those of another commit, side by side in one
process, node for node.

Run from the repository root: ``.venv/bin/python -m benchmarks.search_side_by_side --base main``. The ``planners``
package of ``--base`` is extracted (``git archive``) into a temporary folder as ``planners_old``, its imports
renamed, so both versions run in this process, each on its own world of the same scenario. Each round plans with
the old and then the new version; the figures are medians of the planning thread's CPU time (``time.thread_time``:
a busy machine inflates it less than wall time) and the search's own timing. Every pair must return the same
status, expansions and paths (raw, pruned, smoothed), else the script stops.
"""

from __future__ import annotations

import argparse
import importlib
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def extract_old(base: str, into: Path) -> ModuleType:
    """The ``planners`` package of commit ``base`` as the importable package ``planners_old``."""
    data = subprocess.run(["git", "archive", base, "planners"], cwd=REPO, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    (into / "planners").rename(into / "planners_old")
    for path in (into / "planners_old").rglob("*.py"):
        text = re.sub(r"\bfrom planners(\.| )", r"from planners_old\1", path.read_text())
        path.write_text(re.sub(r"\bimport planners\b", "import planners_old", text))
    sys.path.insert(0, str(into))
    return importlib.import_module("planners_old")


def _same(a: Any, b: Any) -> bool:
    return bool(
        a.status.value == b.status.value
        and a.expansions == b.expansions
        and np.array_equal(a.path_enu_m, b.path_enu_m)
        and all(np.array_equal(a.stages[k], b.stages[k]) for k in a.stages)
    )


def _median_ms(values: list[float]) -> float:
    return statistics.median(values) * 1e3


def compare(old: ModuleType, new: ModuleType, doc: Any, label: str, planner: str, runs: int) -> None:
    """Medians of ``runs`` alternating plans of both versions: CPU time and search time."""
    old_sc, new_sc = old.load_scenario(doc), new.load_scenario(doc)
    first_old, first_new = old.plan(old_sc, planner), new.plan(new_sc, planner)
    if not _same(first_old, first_new):
        raise SystemExit(f"{label} {planner}: the versions differ")
    cpu: dict[str, list[float]] = {"old": [], "new": []}
    search: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(runs):
        for name, package, scenario in (("old", old, old_sc), ("new", new, new_sc)):
            c0 = time.thread_time()
            result = package.plan(scenario, planner)
            cpu[name].append(time.thread_time() - c0)
            search[name].append(result.timing_ms["search"] / 1e3)
    exp = first_new.expansions
    so, sn = _median_ms(search["old"]), _median_ms(search["new"])
    co, cn = _median_ms(cpu["old"]), _median_ms(cpu["new"])
    print(
        f"{label:<24} {planner:<9} {exp:7d} expansions | plan CPU old {co:8.3f} ms new {cn:8.3f} ms "
        f"(new/old {cn / co:.3f}) | search old {so:8.3f} ms ({exp / so / 1e3:.2f} M/s) new {sn:8.3f} ms "
        f"({exp / sn / 1e3:.2f} M/s, new/old {sn / so:.3f})",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="main", help="the commit to compare against (default: main)")
    parser.add_argument("--runs", type=int, default=21)
    parser.add_argument("--large", action="store_true", help="also the 200 x 200 x 50 m map with 8000 obstacles")
    args = parser.parse_args()
    import planners as new

    with tempfile.TemporaryDirectory(prefix="planners-old-") as folder:
        old = extract_old(args.base, Path(folder))
        cases: list[tuple[str, Any]] = [(f"paper-map{i}", REPO / "scenarios" / f"paper-map{i}.json") for i in (4, 5, 6)]
        if args.large:
            from msf_gcs import worlds

            cases.append(("random-200x200x50-8000", worlds.random_boxes(42)))
        for label, doc in cases:
            for planner in ("msf-mtpo", "astar"):
                runs = args.runs if "paper" in label else max(3, args.runs // 5)
                compare(old, new, doc, label, planner, runs)


if __name__ == "__main__":
    main()
