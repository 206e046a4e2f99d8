"""The paper's dynamic scene (``scenarios/paper-dynamic.json``) with 20 seeds of its movers (run manually).

    nice -n 10 .venv/bin/python -m benchmarks.paper_scene                   # 20 seeds, avoider apf
    nice -n 10 .venv/bin/python -m benchmarks.paper_scene --seeds 5 --avoider position

Each seed k redraws the two circling movers' speed sequences (``seed`` 11 + 2k and 12 + 2k); the ground loop
flies the plan in the lockstep harness from take-off to landing. Reported from the truth, beside the paper's
figures for its one scene (length 29.6539 m, minimum distance 1.25 m, total steering 632.59 deg): flown length
(start to goal), minimum distance from the vehicle's centre to a mover's surface, total steering of the flown
track resampled every 0.1 m, and the outcome.
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

import numpy as np

from msf_gcs.avoidbench import Truth, total_steering_deg
from msf_gcs.flight import FlightConfig, FlightController, FlightPlan, fly_lockstep, make_avoider
from msf_gcs.plan_file import plan_to_dict
from planners import load_scenario, plan
from sim import read_scenario

SCENE = Path(__file__).resolve().parent.parent / "scenarios" / "paper-dynamic.json"


def fly_seed(k: int, avoider: str) -> dict[str, object]:
    doc = json.loads(SCENE.read_text(encoding="utf-8"))
    doc = copy.deepcopy(doc)
    for i, mover in enumerate(doc["dynamic_obstacles"]):
        mover["motion"]["seed"] = 11 + i + 2 * k
    scenario = load_scenario(doc)
    result = plan(scenario)
    flight_plan = FlightPlan.from_document(plan_to_dict(result, scenario, {}))
    controller = FlightController(flight_plan, make_avoider(avoider, flight_plan), FlightConfig())
    truth = Truth(scenario, 200.0)
    run = fly_lockstep(read_scenario(doc), controller, max_sim_s=200.0, observe=truth)
    t = np.asarray(truth.t)
    inside = (t >= controller.follow_start_s) & (t <= controller.follow_end_s)
    track = np.asarray(truth.pos)[inside]
    flown = float(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1)))
    airborne = t >= controller.takeoff_s
    events = [e["event"] for e in run.events]
    return {
        "seed": k,
        "outcome": run.outcome.reason if run.outcome else "none",
        "code": run.outcome.code if run.outcome else None,
        "collision": truth.collided_at is not None or "collision" in events,
        "plan_length_m": round(result.metrics.length_m, 3) if result.metrics else None,
        "flown_length_m": round(flown, 3),
        "min_distance_m": round(float(np.min(np.asarray(truth.dyn)[airborne])), 3),
        "total_steering_deg": round(total_steering_deg(track), 1),
        "limit_clamps": events.count("limit_clamp"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--avoider", default="apf")
    args = parser.parse_args()
    rows = [fly_seed(k, args.avoider) for k in range(args.seeds)]
    for row in rows:
        print(json.dumps(row))
    ok = sum(r["code"] == 0 for r in rows)
    coll = sum(bool(r["collision"]) for r in rows)
    lengths = [float(r["flown_length_m"]) for r in rows]  # type: ignore[arg-type]
    dists = [float(r["min_distance_m"]) for r in rows]  # type: ignore[arg-type]
    turns = [float(r["total_steering_deg"]) for r in rows]  # type: ignore[arg-type]
    print(
        f"{args.avoider}: {ok}/{len(rows)} landed at the goal, {coll} collisions; flown length median "
        f"{np.median(lengths):.2f} m (range {min(lengths):.2f}-{max(lengths):.2f}; paper 29.6539), min distance to "
        f"the movers {min(dists):.2f} m (median {np.median(dists):.2f}; paper 1.25), total steering median "
        f"{np.median(turns):.1f} deg (paper 632.59)"
    )


if __name__ == "__main__":
    main()
