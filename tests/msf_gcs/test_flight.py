"""The offboard ground loop: the paper scene in the lockstep harness, a frozen telemetry stream, the setpoint
stream, and the flight's summary (the UDP flight with MAVSDK watching is in ``test_fly_udp``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msf_gcs.flight import FlightConfig, FlightController, FlightPlan, flight_summary, fly_lockstep, make_avoider
from msf_gcs.plan_file import plan_to_dict
from planners import load_scenario, plan
from sim import read_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _paper_plan() -> tuple[FlightPlan, Any]:
    scenario = load_scenario(SCENARIOS / "paper-dynamic.json")
    document = plan_to_dict(plan(scenario), scenario, {})
    return FlightPlan.from_document(document), read_scenario(SCENARIOS / "paper-dynamic.json")


@pytest.fixture(scope="module")
def paper_flight() -> tuple[FlightController, Any]:
    flight_plan, sim_scenario = _paper_plan()
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), FlightConfig())
    result = fly_lockstep(sim_scenario, controller, max_sim_s=200.0)
    return controller, result


def test_paper_scene_lands_at_the_goal_without_collision(paper_flight: tuple[FlightController, Any]) -> None:
    controller, result = paper_flight
    assert result.outcome is not None and result.outcome.code == 0, result.outcome
    assert controller.goal_distance_m <= 1.0
    kinds = [e["event"] for e in result.events]
    assert "collision" not in kinds and "geofence_breach" not in kinds and "failsafe" not in kinds
    assert "limit_clamp" not in kinds  # every setpoint already inside the vehicle's limits
    assert [e["event"] for e in result.events if e["event"] == "landed"] == ["landed"]


def test_paper_scene_setpoint_stream_keeps_its_rate(paper_flight: tuple[FlightController, Any]) -> None:
    controller, _ = paper_flight
    summary = flight_summary(controller)
    stats = summary["setpoints"]
    assert stats["rate_hz"] == pytest.approx(20.0, rel=0.05)
    assert stats["gaps_over_3_periods"] == 0
    assert summary["outcome"]["code"] == 0 and summary["collisions_reported"] == []
    assert summary["flown_length_m"] >= summary["path_length_m"] * 0.98
    assert summary["min_static_m"] >= 0.5 - 0.05


def test_paper_scene_truth_clearance_from_the_log(paper_flight: tuple[FlightController, Any]) -> None:
    _, result = paper_flight
    records = [r for r in result.records if r["mode"] == "OFFBOARD"]
    assert records and all("dynamic_enu_m" in r for r in records)
    pos = np.array([r["pos_enu_m"] for r in records])
    for key in records[0]["dynamic_enu_m"]:
        centres = np.array([r["dynamic_enu_m"][key] for r in records])
        assert float(np.min(np.linalg.norm(pos - centres, axis=1))) - 0.5 > 0.3  # mover radius 0.5, vehicle 0.3


def test_frozen_telemetry_holds_within_one_tick() -> None:
    flight_plan, sim_scenario = _paper_plan()
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), FlightConfig())
    freeze = {"at": math.inf}

    def frozen(msg: Any, t: float) -> bool:
        if controller.phase.value == "follow" and controller.follow_start_s + 3.0 <= t and math.isinf(freeze["at"]):
            freeze["at"] = t
        return msg.get_type() == "LOCAL_POSITION_NED" and t >= freeze["at"]

    def stop(_: Any) -> bool:
        return any(e.kind == "avoider" and "hold" in e.detail for e in controller.events)

    fly_lockstep(sim_scenario, controller, max_sim_s=40.0, drop_down=frozen, observe=stop, stop_on_collision=True)
    hold = next(e for e in controller.events if e.kind == "avoider" and e.detail.startswith("hold"))
    assert "stale" in hold.detail
    stale_after = 0.5  # ApfParams.stale_after_s
    period = 1.0 / controller.config.rate_hz
    assert freeze["at"] + stale_after <= hold.t_s <= freeze["at"] + stale_after + period + 0.02 + 1e-6


def test_operator_stop_ends_streaming_and_commands_hold() -> None:
    flight_plan, sim_scenario = _paper_plan()
    controller = FlightController(flight_plan, make_avoider("apf", flight_plan), FlightConfig())
    stopped: dict[str, float] = {}
    original = controller.on_tick

    def tick(now_s: float) -> list[Any]:
        out = original(now_s)
        if controller.phase.value == "follow" and now_s >= controller.follow_start_s + 2.0 and not stopped:
            stopped["at"] = now_s
            out += controller.stop(now_s)
        return out

    controller.on_tick = tick  # type: ignore[method-assign]
    result = fly_lockstep(sim_scenario, controller, max_sim_s=60.0)
    assert result.outcome is not None and result.outcome.code == 130
    assert "Hold commanded" in result.outcome.reason
    assert controller.streamer is not None and not controller.streamer.streaming
    modes = [e for e in result.events if e["event"] == "mode"]
    assert modes[-1]["mode"] == "HOLD" and modes[-1]["t"] >= stopped["at"]
    assert "failsafe" not in [e["event"] for e in result.events]
