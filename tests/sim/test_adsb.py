"""ADS-B reports per the scenario's ``traffic`` block, as a pymavlink ground station sees them over loopback UDP:
rate, latency (the report describes the obstacle ``latency_s`` earlier), ``tslc``, Gaussian noise, dropout,
callsign, stable ICAO address, emitter type and flags. The truth comes from ``planners.dynamic``, not the sim."""

from __future__ import annotations

import math
import time
from collections import defaultdict
from typing import Any

import numpy as np
import pymap3d
import pytest
from pymavlink import mavutil

from planners import load_scenario
from sim.autopilot import Autopilot
from sim.scenario import read_scenario

from ..planners.test_dynamic import base
from .helpers import RunningSim, of_type, run_for

TRAFFIC = {"rate_hz": 5.0, "latency_s": 1.25, "pos_sigma_m": 0.1, "vel_sigma_mps": 0.1, "dropout": 0.25, "seed": 5}
MOVERS = [
    {"id": "east", "radius_m": 0.5, "motion": {"type": "line", "start": [2, 3, 2], "velocity_mps": [2.0, 0.0, 0.3]}},
    {"id": "north", "radius_m": 0.5, "motion": {"type": "line", "start": [10, 1, 4], "velocity_mps": [0.0, 1.0, 0.0]}},
    {
        "id": "walker",
        "radius_m": 1.0,
        "motion": {
            "type": "erratic",
            "start": [10, 5, 4],
            "speed_mps": 1.5,
            "period_s": 1.0,
            "turn_max_deg": 60,
            "climb_mps": 0.4,
            "seed": 2,
        },
    },
]
HOME = (47.0, 8.0, 400.0)


def _collect(data: dict[str, Any], sim_seconds: float) -> list[tuple[float, Any]]:
    """(send time from the latest time_boot_ms, ADSB_VEHICLE) pairs received by a pymavlink client; the first pair
    is (the vehicle time of the first message heard, None): the vehicle streams to a peer once it has heard it."""
    with RunningSim(read_scenario(data), ["udpin:127.0.0.1:0"], 10.0) as sim:
        port = int(sim.addresses[0].rsplit(":", 1)[1])
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=245, source_component=190)
        try:
            reports, boot_ms, deadline, beat = [], 0, time.monotonic() + 60.0, 0.0
            while time.monotonic() < deadline and boot_ms < sim_seconds * 1000:
                if time.monotonic() - beat > 0.2:
                    conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # the vehicle answers whoever sends to it
                    beat = time.monotonic()
                msg = conn.recv_match(blocking=True, timeout=0.05)
                if msg is None:
                    continue
                if hasattr(msg, "time_boot_ms"):
                    if not reports:
                        reports.append((int(msg.time_boot_ms) / 1000.0, None))
                    boot_ms = max(boot_ms, int(msg.time_boot_ms))
                if msg.get_type() == "ADSB_VEHICLE":
                    reports.append((boot_ms / 1000.0, msg))
            return reports
        finally:
            conn.close()


def _enu(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    x, y, z = pymap3d.geodetic2enu(msg.lat * 1e-7, msg.lon * 1e-7, msg.altitude * 1e-3, *HOME)
    heading = math.radians(msg.heading / 100.0)
    speed = msg.hor_velocity / 100.0
    return np.array([x, y, z]), np.array([speed * math.sin(heading), speed * math.cos(heading), msg.ver_velocity / 100])


@pytest.mark.timeout(120)
def test_reports_over_udp_follow_the_traffic_block() -> None:
    data = base(MOVERS, traffic=TRAFFIC)
    truth = {d.id: d for d in load_scenario(data).dynamic_obstacles}
    (heard_s, _), *reports = _collect(data, sim_seconds=30.0)
    by_id: dict[str, list[tuple[float, Any]]] = defaultdict(list)
    for sent_s, msg in reports:
        by_id[msg.callsign].append((sent_s, msg))
    assert set(by_id) == set(truth)
    icaos = {callsign: {m.ICAO_address for _, m in items} for callsign, items in by_id.items()}
    assert all(len(v) == 1 for v in icaos.values()) and len({next(iter(v)) for v in icaos.values()}) == 3
    for _, msg in reports:
        assert msg.emitter_type == 14 and msg.tslc == 1 and msg.altitude_type == 1
        assert msg.flags & 0b11111 == 0b11111 and msg.flags & 128  # vertical velocity valid
    first = min(sent for sent, _ in reports)
    # nothing before the latency has elapsed; then the first send tick (5 Hz), once the vehicle hears this client
    assert 1.25 <= first <= max(1.25, heard_s) + 0.2 + 0.011, (first, heard_s)
    pos_err, vel_err, undated = [], [], []
    for callsign, items in by_id.items():
        for sent_s, msg in items:
            pos, vel = _enu(msg)
            true_pos, true_vel = (a[0] for a in truth[callsign].states([sent_s - 1.25]))
            pos_err.append(pos - true_pos)
            vel_err.append(vel - true_vel)
            if callsign == "east" and 1.5 < sent_s < 8.0:  # before its first bounce: x = 2 + 2 t
                undated.append(pos[0] - truth[callsign].position_enu_m(sent_s)[0])
    pos_e, vel_e = np.array(pos_err), np.array(vel_err)
    assert np.all(np.abs(pos_e.mean(axis=0)) < 0.05) and np.all(np.abs(vel_e.mean(axis=0)) < 0.05)
    np.testing.assert_allclose(pos_e.std(axis=0), 0.1, rtol=0.3)  # each axis: pos_sigma_m
    np.testing.assert_allclose(vel_e[:, :2].std(axis=0), 0.1, rtol=0.3)
    assert np.mean(undated) == pytest.approx(-2.0 * 1.25, abs=0.1)  # the report is 1.25 s old
    # dropout 0.25 per report: send ticks at 5 Hz from the first report on
    ticks = round((max(sent for sent, _ in reports) - first) * 5.0) + 1
    kept = [len(items) / ticks for items in by_id.values()]
    assert all(0.6 < k < 0.9 for k in kept), kept


def test_reports_are_seeded_and_exact_without_noise() -> None:
    def reports(traffic: dict[str, Any]) -> list[Any]:
        ap = Autopilot(read_scenario(base(MOVERS, traffic=traffic)))
        return of_type(run_for(ap, 6.0), "ADSB_VEHICLE")

    noisy = [(m.callsign, m.lat, m.lon, m.altitude, m.hor_velocity) for m in reports(TRAFFIC)]
    assert noisy == [(m.callsign, m.lat, m.lon, m.altitude, m.hor_velocity) for m in reports(TRAFFIC)]
    other = [(m.callsign, m.lat, m.lon, m.altitude, m.hor_velocity) for m in reports({**TRAFFIC, "seed": 6})]
    assert other != noisy
    exact = reports({"rate_hz": 2.0})
    assert len(exact) == 3 * 13 and {m.tslc for m in exact} == {0}  # t = 0.01, 0.5, ..., 6.0 s; nothing dropped
    truth = {d.id: d for d in load_scenario(base(MOVERS)).dynamic_obstacles}
    for msg in exact[-3:]:  # sent at t = 6.0 s
        pos, vel = _enu(msg)
        np.testing.assert_allclose(pos, truth[msg.callsign].position_enu_m(6.0), atol=0.02)
        np.testing.assert_allclose(vel, truth[msg.callsign].velocity_enu_mps(6.0), atol=0.015)
