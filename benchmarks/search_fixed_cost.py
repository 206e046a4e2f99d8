"""What a grid search costs besides its kernel: the search lap of ``plan`` (what ``msf-gcs bench`` divides the
expansions by) against the time inside the search kernel, for this checkout and another commit side by side.

Run from the repository root: ``.venv/bin/python -m benchmarks.search_fixed_cost --base main``. Each round plans
with the old and then the new version (``search_side_by_side.extract_old``); the times are recorded around
the calls by wrappers (``search.bidirectional_kernel`` / ``search.astar_kernel``). Prints medians: the search lap (wall
time, what the bench reports, with its expansion rate), then the thread's CPU time of the grid search
(``pipeline._timed_search``: the lap less the start and goal validity tests), of its kernel and of the rest (links,
set-up, path), and the world lap (wall).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from benchmarks.search_side_by_side import REPO, extract_old


def _timed(module: ModuleType, name: str, into: list[float]) -> Any:
    """Wrap ``module.name`` to append the thread's CPU time of each call to ``into``; return the original."""
    kernel = getattr(module, name)

    def timed(*args: Any) -> Any:
        t0 = time.thread_time()
        out = kernel(*args)
        into.append(time.thread_time() - t0)
        return out

    setattr(module, name, timed)
    return kernel


def measure(packages: dict[str, ModuleType], doc: Any, planner: str, runs: int) -> dict[str, dict[str, float]]:
    """Medians (ms) of ``runs`` alternating plans per version."""
    name = "astar_kernel" if planner == "astar" else "bidirectional_kernel"
    laps: dict[str, dict[str, list[float]]] = {
        k: {"search": [], "kernel": [], "world": [], "search_cpu": []} for k in packages
    }
    scenarios = {k: p.load_scenario(doc) for k, p in packages.items()}
    for key, package in packages.items():
        package.plan(scenarios[key], planner)  # warm
    for _ in range(runs):
        for key, package in packages.items():
            search_module = package.search
            kernel_times: list[float] = []
            search_times: list[float] = []
            kernel = _timed(search_module, name, kernel_times)
            timed_search = _timed(package.pipeline, "_timed_search", search_times)
            try:
                result = package.plan(scenarios[key], planner)
            finally:
                setattr(search_module, name, kernel)
                package.pipeline._timed_search = timed_search
            laps[key]["search"].append(result.timing_ms["search"])
            laps[key]["world"].append(result.timing_ms["world"])
            laps[key]["kernel"].append(sum(kernel_times) * 1e3)
            laps[key]["search_cpu"].append(sum(search_times) * 1e3)
    out = {}
    for key, lap in laps.items():
        med = {k: statistics.median(v) for k, v in lap.items()}
        med["rest"] = statistics.median(s - k for s, k in zip(lap["search_cpu"], lap["kernel"], strict=True))
        med["expansions"] = float(result.expansions)
        out[key] = med
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="main")
    parser.add_argument("--runs", type=int, default=41)
    parser.add_argument("--maps", default="4,5,6")
    args = parser.parse_args()
    import planners as new
    import planners.search  # the module the wrapper patches

    with tempfile.TemporaryDirectory(prefix="planners-old-") as folder:
        old = extract_old(args.base, Path(folder))
        import planners_old.search  # type: ignore[import-not-found]  # noqa: F401

        for index in args.maps.split(","):
            doc = REPO / "scenarios" / f"paper-map{index}.json"
            for planner in ("msf-mtpo", "astar"):
                figures = measure({"old": old, "new": new}, doc, planner, args.runs)
                for key, med in figures.items():
                    exp = med["expansions"]
                    print(
                        f"paper-map{index} {planner:<8} {key}: search lap {med['search']:.3f} ms "
                        f"({exp / med['search'] / 1e3:.2f} M/s); CPU: grid search {med['search_cpu']:.3f} ms "
                        f"({exp / med['search_cpu'] / 1e3:.2f} M/s) = kernel {med['kernel']:.3f} ms "
                        f"({exp / med['kernel'] / 1e3:.2f} M/s) + rest {med['rest']:.3f} ms; "
                        f"world lap {med['world']:.3f} ms",
                        flush=True,
                    )
                ratio = figures["new"]["search"] / figures["old"]["search"]
                cpu = figures["new"]["search_cpu"] / figures["old"]["search_cpu"]
                print(f"paper-map{index} {planner:<8} new/old: search lap {ratio:.3f}, grid search CPU {cpu:.3f}")


if __name__ == "__main__":
    main()
