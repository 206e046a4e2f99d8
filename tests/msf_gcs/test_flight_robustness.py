"""The ground loop through a lossy relay (10 % of the MAVLink messages lost each way) with 0.5 s old ADS-B
reports: a frozen telemetry stream still gives HOLD within one control tick of the own state going stale, and a
crossing episode is still flown without a collision. (The full robustness figures, every paper-like, crosser and
head-on episode of the CI subset: ``msf-gcs avoid-bench --tiers T0,T1,T2 --loss 0.1 --adsb-latency 0.5``,
in ``benchmarks/results/robust-loss10-adsb05``.)"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from msf_gcs.avoidbench import run_episode
from msf_gcs.cli import main as msf_gcs
from msf_gcs.flight import FlightConfig, FlightController, FlightPlan, fly_lockstep, make_avoider
from msf_gcs.plan_file import plan_to_dict
from msf_gcs.suite import load_manifest
from planners import load_scenario, plan
from sim import read_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SUITE = Path(__file__).resolve().parents[1] / "fixtures" / "avoid-suite-100"


def test_frozen_telemetry_through_a_lossy_relay_holds_within_one_tick() -> None:
    scenario = load_scenario(SCENARIOS / "paper-dynamic.json")
    flight_plan = FlightPlan.from_document(plan_to_dict(plan(scenario), scenario, {}))
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), FlightConfig())
    freeze = {"at": math.inf}
    last_own = {"t": math.nan}  # the vehicle time of the last LOCAL_POSITION_NED the ground received
    original = controller.on_message

    def on_message(msg: Any, now_s: float) -> list[Any]:
        if msg.get_type() == "LOCAL_POSITION_NED":
            last_own["t"] = msg.time_boot_ms / 1000.0
        return original(msg, now_s)

    controller.on_message = on_message  # type: ignore[method-assign]

    def frozen(msg: Any, t: float) -> bool:
        if controller.phase.value == "follow" and controller.follow_start_s + 3.0 <= t and math.isinf(freeze["at"]):
            freeze["at"] = t
        return msg.get_type() == "LOCAL_POSITION_NED" and t >= freeze["at"]

    def stop(_: Any) -> bool:
        return any(e.kind == "avoider" and e.detail.startswith("hold") for e in controller.events)

    run = fly_lockstep(
        read_scenario(SCENARIOS / "paper-dynamic.json"),
        controller,
        max_sim_s=40.0,
        loss=0.1,
        seed=7,
        drop_down=frozen,
        observe=stop,
        stop_on_collision=True,
    )
    assert run.dropped[0] > 0 and run.dropped[1] > 0  # the relay did lose messages both ways
    hold = next(e for e in controller.events if e.kind == "avoider" and e.detail.startswith("hold"))
    assert "stale" in hold.detail
    stale_after, period = 0.5, 1.0 / controller.config.rate_hz  # ApfParams.stale_after_s; the control period
    assert last_own["t"] <= freeze["at"] + 1e-6
    assert last_own["t"] + stale_after <= hold.t_s <= last_own["t"] + stale_after + period + 1e-6


def test_a_crosser_through_the_lossy_relay_with_late_adsb_is_flown_without_collision() -> None:
    manifest = load_manifest(SUITE / "manifest.json")
    entry = next(e for e in manifest["episodes"] if e["tier"] == "T1")
    row = run_episode(SUITE, entry, manifest, "apf", loss=0.1, adsb_latency_s=0.5).row
    assert row["outcome"] == "success", row
    assert row["loss"] == 0.1 and row["adsb_latency_s"] == 0.5


def test_avoid_bench_tiers_and_latencies(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    argv = ["avoid-bench", "--scenarios", str(SUITE), "--avoiders", "apf", "--no-pictures", "--out", str(out)]
    assert msf_gcs([*argv, "--tiers", "T9"]) == 2
    assert msf_gcs([*argv, "--replan-latency", "-1"]) == 2
    assert msf_gcs([*argv, "--adsb-latency", "11"]) == 2
    run = ["--tiers", "t2", "--episodes", "6", "--loss", "0.1", "--adsb-latency", "0.5", "--replan-latency", "0.2"]
    assert msf_gcs([*argv, *run]) == 0
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [(r["index"], r["tier"]) for r in rows] == [(5, "T2")]  # the head-on episode among the first six
    assert rows[0]["adsb_latency_s"] == 0.5 and rows[0]["replan_latency_s"] == 0.2 and rows[0]["loss"] == 0.1
    assert json.loads((out / "bench.json").read_text())["adsb_latency_s"] == 0.5
    assert msf_gcs([*argv, "--tiers", "T2", "--episodes", "6"]) == 2  # another benchmark's folder: refused
