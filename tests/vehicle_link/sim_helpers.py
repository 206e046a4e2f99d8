"""Running the project's simulator in-process for tests (a thread, ``speedup`` faster than wall time)."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sim import Simulator, parse_url, read_scenario
from tests.vehicle_link.plans import PLAN_300, plan_dict

SPEEDUP = 5.0


@contextmanager
def running_sim(
    tmp_path: Path, urls: list[str], plan_file: Path = PLAN_300, speedup: float = SPEEDUP
) -> Iterator[Simulator]:
    """The simulator for ``plan_file``'s scenario, running in a thread."""
    scenario_file = tmp_path / "scenario.json"
    scenario_file.write_text(json.dumps(plan_dict(plan_file)["scenario"]))
    sim = Simulator(read_scenario(scenario_file), [parse_url(u) for u in urls], speedup=speedup)
    thread = threading.Thread(target=sim.run, name="sim", daemon=True)
    thread.start()
    try:
        yield sim
    finally:
        sim.stop()
        thread.join(10)
        sim.close()
