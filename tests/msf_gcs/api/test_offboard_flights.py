"""``offboard-apf`` flights through the REST API against the embedded simulator (paper-dynamic, loopback UDP): the
APF ground loop runs over the service's own link to the vehicle, lands at the goal, and leaves its states, events,
summary and track (with the ADS-B movers) behind; abort; 409 and 422."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import pytest

from msf_gcs.embedded_sim import EmbeddedSim
from msf_gcs.offboard_flights import state_of_outcome, state_of_phase
from tests.msf_gcs.api.helpers import SCENARIOS, client, scenario_doc

SPEEDUP = 5.0
WALLED_GOAL = {
    "format": "msf-scenario/1",
    "name": "walled-goal",
    "bounds": {"min": [0, 0, 0], "max": [10, 10, 6]},
    "start": [1, 1, 1],
    "goal": [7, 7, 3],
    "home": {"lat_deg": 47.0, "lon_deg": 8.0},
    "obstacles": [
        {"type": "box", "min": lo, "max": hi}
        for lo, hi in (
            ([4.5, 4.5, 0], [9.5, 9.5, 0.5]),
            ([4.5, 4.5, 5.5], [9.5, 9.5, 6]),
            ([4.5, 4.5, 0], [5, 9.5, 6]),
            ([9, 4.5, 0], [9.5, 9.5, 6]),
            ([4.5, 4.5, 0], [9.5, 5, 6]),
            ([4.5, 9, 0], [9.5, 9.5, 6]),
        )
    ],
}  # fmt: skip (as in test_plans.py: the goal walled in, so the plan is stored as no_path)
ENDED = {"landed", "failed", "aborted", "preempted"}


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, EmbeddedSim]]:
    url = f"sqlite:///{tmp_path_factory.mktemp('offboard') / 'offboard.db'}"
    with (
        EmbeddedSim(SCENARIOS / "paper-dynamic.json", speedup=SPEEDUP) as sim,
        client(url, vehicles=(sim.vehicle_url,), link_time_scale=1 / SPEEDUP, plan_timeout_s=60) as api,
    ):
        yield api, sim


def _vehicle(api: Any, sim: EmbeddedSim) -> int:
    """The vehicle's system id once it has a home position (the simulator may have been restarted)."""
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        items = api.get("/v1/vehicles").json()["items"]
        if items and items[0]["home"]["lat_deg"] is not None and items[0]["connected"]:
            sysid: int = items[0]["sysid"]
            return sysid
        time.sleep(0.1)
    raise AssertionError("the simulator's vehicle never showed up")


def _plan(api: Any) -> str:
    created = api.post("/v1/plans", json={"scenario": scenario_doc("paper-dynamic")})
    assert created.status_code == 201, created.text
    plan_id: str = created.json()["id"]
    return plan_id


def _poll(api: Any, location: str, done: set[str], timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    body: dict[str, Any] = {}
    while time.monotonic() < deadline:
        body = api.get(location).json()
        if body["state"] in done:
            return body
        time.sleep(0.1)
    raise AssertionError(f"{location} never reached {done}: {body}")


def test_offboard_flight_lands_at_the_goal_and_keeps_states_summary_and_track(service: tuple[Any, EmbeddedSim]) -> None:
    api, sim = service
    sysid = _vehicle(api, sim)
    plan_id = _plan(api)
    started = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan_id, "mode": "offboard-apf"})
    assert started.status_code == 202, started.text
    assert started.json()["mode"] == "offboard-apf"
    location = started.headers["location"]
    busy = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan_id, "mode": "offboard-apf"})
    assert (busy.status_code, busy.json()["type"]) == (409, "/problems/vehicle-busy")
    flight = _poll(api, location, ENDED, timeout_s=60)
    summary = flight["summary"]
    assert flight["state"] == "landed", summary
    assert summary["outcome"]["code"] == 0 and summary["reason"].startswith("landed")
    assert summary["landed_goal_distance_m"] <= 1.0
    assert summary["collisions_reported"] == []
    assert summary["avoider"] == "apf" and summary["setpoints"]["count"] > 100
    # a shared machine may stall a thread now and then: what matters is that the vehicle never lost the stream
    assert summary["setpoints"]["longest_gap_s"] < 1.0  # the simulator's COM_OF_LOSS_T (vehicle seconds)
    assert summary["min_dynamic_m"] is not None and summary["min_dynamic_m"] > 0.0
    events = api.get(f"{location}/events").json()["items"]
    states = [e["payload"]["state"] for e in events if e["kind"] == "flight.state"]
    assert states == ["arming", "airborne", "landing", "landed"]
    phases = [e["payload"]["detail"] for e in events if e["kind"] == "flight.event" and e["payload"]["kind"] == "phase"]
    assert phases[-3:] == ["offboard", "follow", "land"]
    track = api.get(f"{location}/track").json()["points"]
    assert len(track) >= summary["track_points"] > 20  # and a few more on the ground after landing
    goal = scenario_doc("paper-dynamic")["goal"]
    last = track[-1]
    assert math.hypot(last["x_m"] - goal[0], last["y_m"] - goal[1]) <= 1.0 and last["z_m"] < 0.2
    assert summary["disarmed"] is True and api.get(f"/v1/vehicles/{sysid}").json()["armed"] is False
    assert "OFFBOARD" in {p["mode"] for p in track}
    seen = set().union(*(p["movers"] for p in track))
    assert seen == {"dyn-1", "dyn-2"}  # the ADS-B tracks, as the ground saw them
    stored = api.get(location).json()  # read back from the database once ended
    assert stored["summary"]["flown_length_m"] == summary["flown_length_m"]
    assert api.post(f"{location}/abort").status_code == 409
    assert api.get(f"/v1/vehicles/{sysid}").json()["busy_with"] is None


def test_offboard_abort_holds_then_returns_to_launch(service: tuple[Any, EmbeddedSim]) -> None:
    api, sim = service
    sysid = _vehicle(api, sim)
    started = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": _plan(api), "mode": "offboard-apf"})
    assert started.status_code == 202, started.text
    location = started.headers["location"]
    deadline = time.monotonic() + 30
    while api.get(location).json()["summary"].get("progress", {}).get("phase") != "follow":
        assert time.monotonic() < deadline, api.get(location).json()["summary"].get("reason")
        time.sleep(0.05)
    aborted = api.post(f"{location}/abort")
    assert aborted.status_code == 202
    body = aborted.json()
    assert body["state"] == "aborted"
    assert body["summary"]["abort"] == "hold, then rtl: accepted"
    assert body["summary"]["outcome"]["code"] == 130  # the loop stopped streaming and commanded Hold
    deadline = time.monotonic() + 10
    while api.get(f"/v1/vehicles/{sysid}").json()["mode"] != "RTL" and time.monotonic() < deadline:
        time.sleep(0.05)
    vehicle = api.get(f"/v1/vehicles/{sysid}").json()
    assert vehicle["mode"] in ("RTL", "LAND") and vehicle["busy_with"] is None
    modes = [p["mode"] for p in api.get(f"{location}/track").json()["points"]]
    assert "OFFBOARD" in modes
    # never OFFBOARD after the stream stopped: the first mode after OFFBOARD is Hold (or already RTL)
    after = modes[len(modes) - modes[::-1].index("OFFBOARD") :]
    assert not after or after[0] in ("HOLD", "RTL")
    # back on the ground before the next test flies
    deadline = time.monotonic() + 60
    while api.get(f"/v1/vehicles/{sysid}").json()["armed"] and time.monotonic() < deadline:
        time.sleep(0.2)


def test_offboard_flight_refusals(service: tuple[Any, EmbeddedSim]) -> None:
    api, sim = service
    sysid = _vehicle(api, sim)
    unknown = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": "nope", "mode": "offboard-apf"})
    assert (unknown.status_code, unknown.json()["type"]) == (422, "/problems/unknown-plan")
    failed = api.post("/v1/plans", json={"scenario": WALLED_GOAL})
    assert (failed.status_code, failed.json()["type"]) == (422, "/problems/no-path"), failed.text
    stored_id = failed.json()["plan_id"]
    refused = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": stored_id, "mode": "offboard-apf"})
    assert (refused.status_code, refused.json()["type"]) == (422, "/problems/plan-not-flyable")
    assert refused.json()["detail"].startswith("/plan_id: ") and "'no_path'" in refused.json()["detail"]
    bad_mode = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": "x", "mode": "teleport"})
    assert bad_mode.status_code == 422 and bad_mode.json()["errors"][0]["pointer"] == "/mode"
    assert api.post("/v1/flights", json={"vehicle": 77, "plan_id": "x", "mode": "offboard-apf"}).status_code == 404


def test_phase_and_outcome_states() -> None:
    assert state_of_phase("created", "arm") == "arming"
    assert state_of_phase("arming", "takeoff") == "airborne"
    assert state_of_phase("airborne", "follow") is None  # already airborne
    assert state_of_phase("airborne", "land") == "landing"
    assert state_of_phase("landing", "stopping") is None
    assert state_of_phase("landed", "arm") is None  # never back
    assert [state_of_outcome(c) for c in (0, 1, 5, 6, 7, 130)] == [
        "landed", "failed", "failed", "preempted", "failed", "aborted"
    ]  # fmt: skip
