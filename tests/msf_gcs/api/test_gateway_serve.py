"""``msf-gcs serve --gcs``: a GCS uploads through the service's gateway; the REST side sees the brokered mission."""

from __future__ import annotations

import time
from typing import Any

import pytest

from msf_gcs.cli.serve_cmd import check_gateway
from msf_gcs.embedded_sim import EmbeddedSim
from msf_gcs.settings import Settings
from tests.msf_gcs.api.helpers import SCENARIOS, client
from tests.msf_gcs.gateway.helpers import map4, sparse_mission
from tests.msf_gcs.gateway.qgc import QgcClient

SPEEDUP = 5.0


@pytest.mark.timeout(600)  # a fresh checkout compiles the planner's kernels during the warm-up
def test_a_gcs_upload_through_serve_is_a_mission_of_the_rest_side(tmp_path: Any) -> None:
    url = f"sqlite:///{tmp_path / 'gw.db'}"
    scenario = str(SCENARIOS / "paper-map4.json")
    with (
        EmbeddedSim(scenario, speedup=SPEEDUP) as sim,
        client(url, vehicles=(sim.vehicle_url,), scenario=scenario, gcs=("tcpin:127.0.0.1:0",),
               link_time_scale=1 / SPEEDUP) as api,
    ):  # fmt: skip
        gateway = api.app.state.services.extras["gateway"]  # type: ignore[attr-defined]
        deadline = time.monotonic() + 20
        while not api.get("/v1/vehicles").json()["items"] and time.monotonic() < deadline:
            time.sleep(0.1)
        # the planning executor is a thread pool here: a cold numba compile in it would hold the GIL for the
        # length of the upload (the process pool of `serve` does not); wait for the warm-up to finish first
        deadline = time.monotonic() + 500
        while not gateway.planner_warm and time.monotonic() < deadline:
            time.sleep(0.2)
        assert gateway.planner_warm, "the gateway's planner warm-up did not finish"
        [vehicle] = api.get("/v1/vehicles").json()["items"]
        qgc = QgcClient(f"tcp:127.0.0.1:{gateway.gcs_endpoints[0].local_port}")
        try:
            qgc.wait_heartbeat()
            result = qgc.upload(sparse_mission(map4()))
        finally:
            qgc.close()
        assert result.ack_type == 0, result
        deadline = time.monotonic() + 10
        finished: list[dict[str, Any]] = []
        while not finished and time.monotonic() < deadline:
            events = api.get("/v1/events").json()["items"]
            finished = [e for e in events if e["kind"] == "mission.finished" and e["payload"].get("source")]
            time.sleep(0.1)
        [event] = finished
        assert event["payload"]["source"] == "gcs:255/190" and event["payload"]["state"] == "succeeded"
        mission = api.get(f"/v1/missions/{event['payload']['mission_id']}").json()
        assert mission["state"] == "succeeded" and mission["vehicle_sysid"] == vehicle["sysid"]
        assert mission["stats"]["source"] == "gcs:255/190" and len(mission["stats"]["sparse"]["items"]) == 7
        assert mission["progress"]["total"] > 3 * 7 and mission["progress"]["sent"] == mission["progress"]["total"]
        after = api.get(f"/v1/vehicles/{vehicle['sysid']}").json()
        assert after["busy_with"] is None and after["mission"]["total"] == mission["progress"]["total"]


def test_gcs_settings_need_one_vehicle_and_a_scenario() -> None:
    with pytest.raises(ValueError, match="exactly one --vehicle"):
        check_gateway(Settings(gcs=("tcpin:127.0.0.1:0",), vehicles=(), scenario="x"))
    with pytest.raises(ValueError, match="needs --scenario"):
        check_gateway(Settings(gcs=("tcpin:127.0.0.1:0",), vehicles=("udpin:127.0.0.1:0",)))
    with pytest.raises(ValueError, match="udpin:, udpout:, tcpin: or tcp:"):
        check_gateway(Settings(gcs=("/dev/ttyUSB0",), vehicles=("udpin:127.0.0.1:0",), scenario="x"))
    check_gateway(Settings(gcs=("tcpin:127.0.0.1:0",), vehicles=("udpin:127.0.0.1:0",), gcs_mission="pass"))
