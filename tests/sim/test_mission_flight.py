"""Mission execution in simulation time: take-off, dense fly-through waypoints, speed change, land; every item
reached once and in order, MISSION_CURRENT states, limits held at every step, and behaviour independent of
``--speedup``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim.autopilot import Autopilot
from sim.frames import Frames
from sim.modes import Mode
from sim.runner import Simulator
from sim.transport import parse_url

from .helpers import Gcs, free_udp_port, of_type, run_checked, scenario

SC = scenario("paper-map1")
FRAMES = Frames(home=SC.home, spawn_enu_m=SC.spawn_enu_m)


def _arc_route() -> list[tuple[float, float, float]]:
    """A smoothed quarter circle of radius 3 m, points 0.4 m apart, climbing gently (as the planner makes)."""
    cx, cy, radius = 2.0, 5.0, 3.0
    count = 12
    points = [(2.0, 2.0, 3.0)]
    for k in range(1, count + 1):
        phase = -math.pi / 2 + (math.pi / 2) * k / count
        points.append((cx + radius * math.cos(phase) * 1.0 + 0.0, cy + radius * math.sin(phase), 3.0 + 0.05 * k))
    return points


def _items(gcs: Gcs, route: list[tuple[float, float, float]], speed_mps: float) -> list:
    def latlon(x: float, y: float) -> tuple[int, int]:
        lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
        return round(lat * 1e7), round(lon * 1e7)

    items = [gcs.mission_item_int(1, 1, 0, 3, 22, 1, 1, 0, 0, 0, math.nan, *latlon(*route[0][:2]), route[0][2], 0)]
    items.append(gcs.mission_item_int(1, 1, 1, 2, 178, 0, 1, 1, speed_mps, -1, 0, 0, 0, 0.0, 0))
    for x, y, z in route[1:]:
        items.append(gcs.mission_item_int(1, 1, len(items), 3, 16, 0, 1, 0, 0.3, 0, math.nan, *latlon(x, y), z, 0))
    items.append(
        gcs.mission_item_int(1, 1, len(items), 3, 21, 0, 1, 0, 0, 0, math.nan, *latlon(*route[-1][:2]), 0.0, 0)
    )
    return items


def _upload(ap: Autopilot, gcs: Gcs, items: list) -> None:
    ap.on_message(gcs.mission_count(1, 1, len(items), 0), ap.t_s)
    for item in items:
        out = ap.on_message(item, ap.t_s)
    assert [m.type for m in of_type(out, "MISSION_ACK")] == [0]


def test_dense_mission_flown_through_with_every_item_reached() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    route = _arc_route()
    items = _items(gcs, route, speed_mps=1.5)
    _upload(ap, gcs, items)
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
    assert ap.mode == Mode.MISSION
    speeds: list[tuple[int, float]] = []

    def record(a: Autopilot) -> bool:
        speeds.append((a.mission.current, math.hypot(*a.state.vel_ned_mps[:2])))
        return not a.state.armed

    out = run_checked(ap, 80.0, stop=record)
    assert not ap.state.armed and ap.state.landed
    reached = [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")]
    assert reached == list(range(len(items)))
    states = [(m.seq, m.mission_state) for m in of_type(out, "MISSION_CURRENT")]
    assert states[0][1] in (2, 3) and states[-1] == (len(items) - 1, 5)
    assert {s for _, s in states} >= {3, 5}
    assert ap.mode == Mode.HOLD
    middle = [v for seq, v in speeds if 4 <= seq <= len(items) - 4]
    assert min(middle) > 0.8 and max(middle) <= 1.5 + 1e-9  # flown through at the DO_CHANGE_SPEED speed
    end = ap.pos_enu()
    assert math.hypot(end[0] - route[-1][0], end[1] - route[-1][1]) < 0.4


def test_mission_items_cannot_exceed_limits_in_flight() -> None:
    """A mission at max speed through dense corners still respects every limit (checked each step)."""
    ap, gcs = Autopilot(SC), Gcs()
    _upload(ap, gcs, _items(gcs, _arc_route(), speed_mps=SC.limits.max_speed_mps))
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 300, 0, 0, 0, 0, 0, 0, 0, 0), ap.t_s)
    assert ap.mode == Mode.MISSION
    run_checked(ap, 60.0, stop=lambda a: not a.state.armed)
    assert not ap.state.armed


def _scripted_run(speedup: float, log: Path) -> list[dict]:
    sc = scenario("paper-dynamic")
    port = free_udp_port()  # nobody listens there: the run is driven in-process
    sim = Simulator(sc, [parse_url(f"udpout:127.0.0.1:{port}")], speedup=speedup, log_path=log)
    try:
        gcs, ap = Gcs(), sim.autopilot
        _upload(ap, gcs, _items(gcs, _arc_route(), speed_mps=2.0))
        ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
        ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
        sim.run(duration_s=12.0)
    finally:
        sim.close()
    return [json.loads(line) for line in log.read_text().splitlines()]


@pytest.mark.timeout(60)
def test_speedup_leaves_behaviour_identical_in_simulation_time(tmp_path: Path) -> None:
    slow = _scripted_run(2.0, tmp_path / "slow.jsonl")
    fast = _scripted_run(40.0, tmp_path / "fast.jsonl")
    assert slow == fast
    states = [r for r in slow if "pos_enu_m" in r]
    assert len(states) >= 120  # >= 10 Hz of simulation time
    times = np.array([r["t"] for r in states])
    assert np.all(np.diff(times) <= 0.1 + 1e-9)
    assert any(r.get("event") == "mode" for r in slow)
    assert max(r["pos_enu_m"][2] for r in states) > 2.9 and set(states[-1]["dynamic_m"]) == {"dyn-1", "dyn-2"}


def test_first_waypoint_high_above_a_hovering_vehicle_is_reached_within_the_pitch_limit() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    ap.params.set("MIS_TAKEOFF_ALT", 2.0)
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 22, 0, *([math.nan] * 7)), ap.t_s)
    run_checked(ap, 15.0, stop=lambda a: a.mode == Mode.HOLD)
    route = [(2.5, 2.0, 6.0), (3.5, 2.0, 6.2), (4.5, 2.3, 6.3)]  # 4 m above, 0.5 m aside: far too steep to fly
    lat_lon = [FRAMES.enu_to_geodetic((x, y, 0.0))[:2] for x, y, _ in route]
    items = [
        gcs.mission_item_int(1, 1, k, 3, 16, 0, 1, 0, 0.3, 0, math.nan, round(la * 1e7), round(lo * 1e7), z, 0)
        for k, ((la, lo), (_, _, z)) in enumerate(zip(lat_lon, route, strict=True))
    ]
    _upload(ap, gcs, items)
    ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
    out = run_checked(ap, 60.0, stop=lambda a: a.mode == Mode.HOLD)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [0, 1, 2]
    assert ap.pos_enu() == pytest.approx(route[-1], abs=0.6)


@pytest.mark.parametrize(
    "limits",
    [
        {"max_pitch_deg": 30, "max_yaw_rate_dps": 45, "max_accel_mps2": 1.5, "max_speed_mps": 3.0,
         "min_speed_mps": 0.5, "cruise_speed_mps": 2.5, "max_turn_deg": 60},
        {"max_pitch_deg": 60, "max_yaw_rate_dps": 120, "max_accel_mps2": 5.0, "max_speed_mps": 8.0,
         "min_speed_mps": 0.0, "cruise_speed_mps": 6.0, "max_turn_deg": 120},
    ],
)  # fmt: skip
def test_other_limits_take_off_mission_offboard_above_rtl(limits: dict[str, float]) -> None:
    """Scenario limits the paper files do not use; every step checked against them."""
    data = json.loads((Path(__file__).resolve().parents[2] / "scenarios" / "paper-map4.json").read_text())
    data["vehicle"].update(limits)
    data["obstacles"] = []
    from sim.scenario import read_scenario

    ap, gcs = Autopilot(read_scenario(data)), Gcs()
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 22, 0, *([math.nan] * 7)), ap.t_s)
    run_checked(ap, 30.0, stop=lambda a: a.mode == Mode.HOLD)
    frames = ap.frames
    route = [(2.0, 2.0, 3.0), (10.0, 2.0, 4.0), (18.0, 6.0, 5.0), (24.0, 12.0, 5.0), (28.0, 20.0, 6.0)]
    items = []
    for k, (x, y, z) in enumerate(route):
        lat, lon, _ = frames.enu_to_geodetic((x, y, 0.0))
        items.append(
            gcs.mission_item_int(1, 1, k, 3, 16, 0, 1, 0, 1.0, 0, math.nan, round(lat * 1e7), round(lon * 1e7), z, 0)
        )
    _upload(ap, gcs, items)
    ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
    out = run_checked(ap, 120.0, stop=lambda a: a.mode == Mode.HOLD)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [0, 1, 2, 3, 4]
    north, east, down = ap.state.pos_ned_m
    target = (north, east, down - 5.0)  # straight above
    for _ in range(1200):
        ap.on_message(gcs.set_position_target_local_ned(0, 1, 1, 1, 2552, *target, 0, 0, 0, 0, 0, 0, 0, 0), ap.t_s)
        if ap.mode != Mode.OFFBOARD:
            ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0), ap.t_s)
        run_checked(ap, 0.05)
        if math.dist(ap.state.pos_ned_m, target) < 0.1:
            break
    assert ap.mode == Mode.OFFBOARD and math.dist(ap.state.pos_ned_m, target) < 0.1
    ap.on_message(gcs.command_long(1, 1, 20, 0, 0, 0, 0, 0, 0, 0, 0), ap.t_s)
    run_checked(ap, 200.0, stop=lambda a: not a.state.armed)
    assert not ap.state.armed and math.hypot(*ap.state.pos_ned_m[:2]) < 0.3


def test_min_speed_is_kept_while_cruising_along_the_legs() -> None:
    data = json.loads((Path(__file__).resolve().parents[2] / "scenarios" / "paper-map1.json").read_text())
    data["vehicle"].update(min_speed_mps=1.2, cruise_speed_mps=1.5)
    from sim.scenario import read_scenario

    ap, gcs = Autopilot(read_scenario(data)), Gcs()
    route = [(2.0, 2.0, 3.0), *((2.0 + 0.8 * k, 2.0 + 0.3 * math.sin(k / 2.0), 3.0) for k in range(1, 16))]
    _upload(ap, gcs, _items(gcs, route, speed_mps=1.5))
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
    cruise: list[float] = []

    def record(a: Autopilot) -> bool:
        if 5 <= a.mission.current <= 12:
            cruise.append(math.hypot(*a.state.vel_ned_mps[:2]))
        return not a.state.armed

    run_checked(ap, 60.0, stop=record)
    assert len(cruise) > 100 and min(cruise) >= 1.2 - 1e-6


def test_hold_at_the_last_waypoint_when_the_mission_is_complete() -> None:
    ap, gcs = Autopilot(SC), Gcs()
    route = [(2.0, 2.0, 3.0), (3.0, 2.0, 3.2), (4.0, 2.2, 3.3)]
    items = []
    for k, (x, y, z) in enumerate(route):
        lat, lon, _ = FRAMES.enu_to_geodetic((x, y, 0.0))
        items.append(gcs.mission_item_int(1, 1, k, 3, 16, 0, 1, 0, 0.5, 0, 0, round(lat * 1e7), round(lon * 1e7), z, 0))
    _upload(ap, gcs, items)
    ap.on_message(gcs.command_long(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), ap.t_s)
    ap.on_message(gcs.command_long(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0), ap.t_s)
    out = run_checked(ap, 40.0, stop=lambda a: a.mode == Mode.HOLD)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [0, 1, 2]
    out = run_checked(ap, 8.0)
    assert ap.pos_enu() == pytest.approx(route[-1], abs=0.05)
    current = of_type(out, "MISSION_CURRENT")[-1]
    assert (current.seq, current.total, current.mission_state) == (2, 3, 5)
