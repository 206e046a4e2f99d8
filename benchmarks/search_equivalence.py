"""Node-for-node equivalence of this checkout's planner with another commit's, on the planner sweep's worlds, the
paper maps 1-6 and the limit-bound battery.

Run from the repository root: ``.venv/bin/python -m benchmarks.search_equivalence --base main``. Each world is
planned by both versions (``search_side_by_side.extract_old``) with ``msf-mtpo`` (26 and 98 moves) and ``astar``;
every pair must have the same status, expansions and paths (raw, pruned, smoothed). Prints each difference and a
closing count.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.planner_sweep import GENERATORS
from benchmarks.search_side_by_side import REPO, _same, extract_old
from msf_gcs import limit_worlds


def worlds_to_check() -> list[tuple[str, Any]]:
    """The sweep's worlds (every generator, seed, resolution and pitch limit, the start jittered as there), the
    paper maps and the limit-bound battery at 1 m."""
    docs: list[tuple[str, Any]] = []
    for (name, make), seed, res, pitch in itertools.product(GENERATORS, range(3), (1.0, 0.5), (45.0, 30.0)):
        doc = make(seed, res)
        if name != "climb":
            doc["vehicle"]["max_pitch_deg"] = pitch
        rng = np.random.default_rng(seed)
        doc["start"] = [v + float(rng.uniform(-0.3, 0.3)) for v in doc["start"]]
        docs.append((f"{name}-{seed}-{res}-{pitch}", doc))
    docs += [(f"paper-map{i}", REPO / "scenarios" / f"paper-map{i}.json") for i in range(1, 7)]
    docs += [(f"limit-{k}", d) for k, d in enumerate(limit_worlds.limit_battery(size="sweep", resolution_m=1.0))]
    return docs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="main", help="the commit to compare against (default: main)")
    args = parser.parse_args()
    import planners as new

    with tempfile.TemporaryDirectory(prefix="planners-old-") as folder:
        old = extract_old(args.base, Path(folder))
        count = differ = 0
        for label, doc in worlds_to_check():
            new_sc = new.load_scenario(copy.deepcopy(doc) if isinstance(doc, dict) else doc)
            old_sc = old.load_scenario(copy.deepcopy(doc) if isinstance(doc, dict) else doc)
            for planner, moves in (("msf-mtpo", 26), ("msf-mtpo", 98), ("astar", 26)):
                a = new.plan(new_sc, planner, neighbourhood=moves)
                b = old.plan(old_sc, planner, neighbourhood=moves)
                count += 1
                if not _same(a, b):
                    differ += 1
                    print(f"DIFFERS {label} {planner} {moves}: {b.status.value}/{b.expansions} -> "
                          f"{a.status.value}/{a.expansions}", flush=True)  # fmt: skip
        print(f"{count} plans compared, {differ} differ", flush=True)


if __name__ == "__main__":
    main()
