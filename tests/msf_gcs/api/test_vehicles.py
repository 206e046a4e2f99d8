"""Vehicles, mission uploads and flights against the project's simulator (embedded, 10x real time, loopback UDP)."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from typing import Any

import pytest

from msf_gcs.embedded_sim import EmbeddedSim
from tests.msf_gcs.api.helpers import SCENARIOS, client, scenario_doc

SPEEDUP = 10.0


@pytest.fixture(scope="module")
def flying(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, int]]:
    url = f"sqlite:///{tmp_path_factory.mktemp('fly') / 'fly.db'}"
    with (
        EmbeddedSim(SCENARIOS / "paper-map1.json", speedup=SPEEDUP) as sim,
        client(url, vehicles=(sim.vehicle_url,), link_time_scale=1 / SPEEDUP) as api,
    ):
        deadline = time.monotonic() + 20
        while not api.get("/v1/vehicles").json()["items"] and time.monotonic() < deadline:
            time.sleep(0.1)
        vehicles = api.get("/v1/vehicles").json()["items"]
        assert vehicles, "the simulator's vehicle never showed up"
        sysid = vehicles[0]["sysid"]
        # HOME_POSITION streams at 0.5 Hz: under load the vehicle can be listed before its first one arrived
        while api.get(f"/v1/vehicles/{sysid}").json()["home"]["lat_deg"] is None and time.monotonic() < deadline:
            time.sleep(0.1)
        yield api, sysid


def _plan(api: Any) -> str:
    created = api.post("/v1/plans", json={"scenario": scenario_doc("paper-map1")})
    assert created.status_code == 201
    plan_id: str = created.json()["id"]
    return plan_id


def _poll(api: Any, location: str, done: set[str], timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body: dict[str, Any] = api.get(location).json()
        if body["state"] in done:
            return body
        time.sleep(0.1)
    raise AssertionError(f"{location} never reached {done}: {body}")


def test_vehicle_state_and_commands(flying: tuple[Any, int]) -> None:
    api, sysid = flying
    vehicle = api.get(f"/v1/vehicles/{sysid}").json()
    assert vehicle["connected"] is True and vehicle["armed"] is False
    assert vehicle["home"]["lat_deg"] == pytest.approx(scenario_doc("paper-map1")["home"]["lat_deg"], abs=1e-3)
    assert api.get("/v1/vehicles/77").status_code == 404
    armed = api.post(f"/v1/vehicles/{sysid}/commands", json={"name": "arm"})
    assert armed.json() == {"name": "arm", "mav_result": 0, "result_name": "ACCEPTED"}
    disarmed = api.post(f"/v1/vehicles/{sysid}/commands", json={"name": "disarm"})
    assert disarmed.json()["mav_result"] == 0
    assert api.post(f"/v1/vehicles/{sysid}/commands", json={"name": "loop"}).status_code == 422


def test_telemetry_websocket_streams_at_the_chosen_rate(flying: tuple[Any, int]) -> None:
    api, sysid = flying
    with api.websocket_connect(f"/v1/vehicles/{sysid}/telemetry/ws?rate_hz=50") as ws:
        frames = [json.loads(ws.receive_text()) for _ in range(10)]
    assert {f["sysid"] for f in frames} == {sysid}
    assert frames[-1]["t_s"] - frames[0]["t_s"] < 2.0
    with api.websocket_connect(f"/v1/vehicles/{sysid}/telemetry/ws?rate_hz=51") as ws:
        closed = ws.receive()
    assert closed["type"] == "websocket.close" and closed["code"] == 1008


def test_mission_upload_reports_progress_and_outcome(flying: tuple[Any, int]) -> None:
    api, sysid = flying
    plan_id = _plan(api)
    started = api.post(f"/v1/vehicles/{sysid}/missions", json={"plan_id": plan_id})
    assert started.status_code == 202
    mission = _poll(api, started.headers["location"], {"succeeded", "failed"})
    assert mission["state"] == "succeeded", mission
    assert mission["progress"]["sent"] == mission["progress"]["total"] > 2
    assert api.post(f"/v1/vehicles/{sysid}/missions", json={"plan_id": "nope"}).status_code == 422


def test_flight_in_mission_mode_lands_and_keeps_its_track(flying: tuple[Any, int]) -> None:
    api, sysid = flying
    plan_id = _plan(api)
    started = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": plan_id, "mode": "mission"})
    assert started.status_code == 202
    location = started.headers["location"]
    busy = api.post(f"/v1/vehicles/{sysid}/missions", json={"plan_id": plan_id})
    assert (busy.status_code, busy.json()["type"]) == (409, "/problems/vehicle-busy")
    flight = _poll(api, location, {"landed", "failed", "aborted", "preempted"}, timeout_s=90)
    assert flight["state"] == "landed", flight["summary"]
    assert flight["summary"]["reason"] == "mission complete"
    track = api.get(f"{location}/track").json()["points"]
    assert len(track) >= 10
    goal = scenario_doc("paper-map1")["goal"]
    closest = min(((p["x_m"] - goal[0]) ** 2 + (p["y_m"] - goal[1]) ** 2) ** 0.5 for p in track)
    assert closest < 1.0
    states = [
        e["payload"]["state"] for e in api.get(f"{location}/events").json()["items"] if e["kind"] == "flight.state"
    ]
    assert states == ["uploading", "arming", "airborne", "landing", "landed"]
    assert api.post(f"{location}/abort").status_code == 409


def test_events_stream_resumes_from_last_event_id(flying: tuple[Any, int]) -> None:
    api, _ = flying
    page = api.get("/v1/events", params={"limit": 3}).json()
    assert len(page["items"]) == 3
    resume_from = page["items"][1]["id"]
    with api.stream(
        "GET", "/v1/events", headers={"Accept": "text/event-stream", "Last-Event-ID": str(resume_from)}
    ) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        ids = []
        for line in r.iter_lines():
            if line.startswith("id: "):
                ids.append(int(line[4:]))
            if len(ids) == 2:
                break
    assert ids == [resume_from + 1, resume_from + 2]


def test_abort_holds_then_returns_to_launch(flying: tuple[Any, int]) -> None:
    api, sysid = flying
    started = api.post("/v1/flights", json={"vehicle": sysid, "plan_id": _plan(api), "mode": "mission"})
    assert started.status_code == 202, started.json()
    location = started.headers["location"]
    _poll(api, location, {"airborne", "landing", "landed", "failed"})
    aborted = api.post(f"{location}/abort")
    assert aborted.status_code == 202
    assert aborted.json()["state"] == "aborted"
    assert aborted.json()["summary"]["abort"] == "hold, then rtl: accepted"
    deadline = time.monotonic() + 10
    while api.get(f"/v1/vehicles/{sysid}").json()["mode"] != "RTL" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert api.get(f"/v1/vehicles/{sysid}").json()["mode"] in ("RTL", "LAND", "HOLD")
    assert api.get(f"/v1/vehicles/{sysid}").json()["busy_with"] is None


def test_vehicle_statustext_becomes_an_event(flying: tuple[Any, int]) -> None:
    api, _ = flying
    texts = [e["payload"]["text"] for e in api.get("/v1/events", params={"limit": 1000}).json()["items"]
             if e["kind"] == "vehicle.statustext"]  # fmt: skip
    assert "Mission finished" in texts


def test_new_statustext_lines_in_a_sliding_window() -> None:
    from msf_gcs.vehicles import new_texts

    assert new_texts((), ("a",)) == ("a",)
    assert new_texts(("a", "b"), ("a", "b", "c")) == ("c",)
    assert new_texts(("a", "b", "c"), ("b", "c", "d", "e")) == ("d", "e")
    assert new_texts(("a",), ("a",)) == ()
