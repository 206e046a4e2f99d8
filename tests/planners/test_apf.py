"""The APF avoider: each force term, the limit shaping, the shield, the state machine and the re-plan trigger."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import load_scenario
from planners.apf import (
    ApfMode,
    ApfParams,
    ApfState,
    ApfWorld,
    OwnState,
    ReplanRequest,
    StepResult,
    Tracks,
    initial_state,
    replanned,
    step,
)
from planners.apf_field import (
    attraction,
    eq24_magnitude,
    make_guide,
    repulsion_position,
    repulsion_velocity,
    static_band,
)
from planners.apf_kernels import shape
from planners.apf_replan import replan
from planners.apf_shield import ShieldLimits, shield
from planners.geometry import pack_obstacles
from planners.scenario import Box, Scenario

Vec = npt.NDArray[np.float64]
DT = 0.05


def free_scenario(**vehicle: float) -> Scenario:
    doc: dict[str, Any] = {
        "format": "msf-scenario/1",
        "name": "free",
        "bounds": {"min": [0, 0, 0], "max": [40, 20, 10]},
        "start": [2, 10, 3],
        "goal": [38, 10, 3],
        "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0},
        "vehicle": dict(vehicle),
        "obstacles": [],
    }
    return load_scenario(doc)


STRAIGHT = np.array([[2.0, 10.0, 3.0], [38.0, 10.0, 3.0]])


def tracks(*rows: tuple[tuple[float, float, float], tuple[float, float, float], float], t_s: float = 0.0) -> Tracks:
    if not rows:
        return Tracks.empty()
    return Tracks(
        ids=tuple(f"t{i}" for i in range(len(rows))),
        pos_enu_m=np.array([r[0] for r in rows], dtype=np.float64),
        vel_enu_mps=np.array([r[1] for r in rows], dtype=np.float64),
        radius_m=np.array([r[2] for r in rows], dtype=np.float64),
        t_s=np.full(len(rows), t_s),
    )


def own(p: Vec, v: Vec, t_s: float) -> OwnState:
    return OwnState(pos_enu_m=np.asarray(p, dtype=np.float64), vel_enu_mps=np.asarray(v, dtype=np.float64), t_s=t_s)


# -- force terms ------------------------------------------------------------------------------------------------


def test_eq24_is_zero_beyond_d0_and_grows_towards_contact() -> None:
    rho = np.array([3.0, 2.0, 1.5, 1.0, 0.5, 0.1, 0.0, -0.2])
    magnitude = eq24_magnitude(rho, eta=5.0, d0_m=2.0)
    assert magnitude[0] == magnitude[1] == 0.0
    assert np.all(np.diff(magnitude[1:]) >= 0.0)
    assert magnitude[-1] == magnitude[-2] > 1e3  # capped at contact, never infinite
    assert magnitude[3] == pytest.approx(5.0 * (1.0 - 0.5) / 1.0)


def test_trajectory_attraction_saturates_instead_of_vanishing() -> None:
    p, goal = np.zeros(3), np.array([10.0, 0.0, 0.0])
    near = attraction(p, goal, np.array([0.0, 1.0, 0.0]), 0.0, 1.5, 3.0)
    far = attraction(p, goal, np.array([0.0, 8.0, 0.0]), 0.0, 1.5, 3.0)
    np.testing.assert_allclose(near, [0.0, 1.5, 0.0])
    np.testing.assert_allclose(far, [0.0, 4.5, 0.0])  # eta * d1, not 0 beyond d1 (the paper's eq. 26)
    goal_only = attraction(p, goal, p, 0.7, 1.5, 3.0)
    np.testing.assert_allclose(goal_only, [0.7, 0.0, 0.0])


def test_velocity_aware_repulsion_acts_before_the_track_is_near() -> None:
    p, v = np.zeros(3), np.array([2.0, 0.0, 0.0])
    coming = (np.array([[6.0, 0.3, 0.0]]), np.array([[-2.0, 0.0, 0.0]]))  # 6 m ahead, head-on, 0.3 m aside
    force_v, rho_v = repulsion_velocity(p, v, *coming, np.array([1.0]), 5.0, 2.0, 3.0)
    force_p, rho_p = repulsion_position(p, coming[0], np.array([1.0]), 5.0, 2.0)
    assert rho_p[0] > 2.0 and not np.any(force_p)  # the paper's form sees nothing yet
    assert rho_v[0] < 0.0  # closest approach 0.3 m: a predicted contact
    assert force_v[1] < 0.0  # pushed to the side away from the track's offset


def test_velocity_aware_repulsion_ignores_a_track_moving_away() -> None:
    p, v = np.zeros(3), np.array([1.0, 0.0, 0.0])
    force, rho = repulsion_velocity(
        p, v, np.array([[-2.5, 0.0, 0.0]]), np.array([[-2.0, 0.0, 0.0]]), np.array([0.9]), 5.0, 2.0, 3.0
    )
    assert rho[0] == pytest.approx(2.5 - 0.9)  # closest now: the relative motion opens
    assert force[0] > 0.0 and force[1] == force[2] == 0.0


def test_exactly_head_on_escapes_to_the_right() -> None:
    p, v = np.zeros(3), np.array([0.0, 2.0, 0.0])  # flying north
    force, _ = repulsion_velocity(
        p, v, np.array([[0.0, 5.0, 0.0]]), np.array([[0.0, -2.0, 0.0]]), np.array([1.0]), 5.0, 2.0, 3.0
    )
    assert force[0] > 0.0 and abs(force[1]) < 1e-9  # east = right of north


def test_static_band_is_thin() -> None:
    kinds, params, _ = pack_obstacles((Box(min_enu_m=(0.0, 0.0, 0.0), max_enu_m=(1.0, 1.0, 1.0)),))
    outside, d_out = static_band(np.array([1.7, 0.5, 0.5]), kinds, params, 0.5, 0.1, 1.0)
    inside, d_in = static_band(np.array([1.52, 0.5, 0.5]), kinds, params, 0.5, 0.1, 1.0)
    assert d_out == pytest.approx(0.7) and not np.any(outside)
    assert d_in == pytest.approx(0.52) and inside[0] > 0.0 and inside[1] == inside[2] == 0.0


def test_guide_projects_in_a_window_and_brakes_for_corners() -> None:
    path = np.array([[0.0, 0.0, 3.0], [10.0, 0.0, 3.0], [10.0, 10.0, 3.0], [0.0, 10.0, 3.0]])
    guide = make_guide(path, math.radians(90.0), 0.2)
    s, foot = guide.project(np.array([5.0, 9.0, 3.0]), 5.0, 0.5, 5.0)
    assert s == pytest.approx(5.0) and foot == pytest.approx([5.0, 0.0, 3.0])  # not the far leg, 1 m away
    corner = guide.corner_speed_mps[1]
    assert corner == pytest.approx(math.radians(90.0) * 0.2 / math.tan(math.radians(45.0)))  # the turn in 1 m
    assert guide.speed_limit_mps(10.0 - 1e-6, 1.5) == pytest.approx(corner, abs=1e-3)
    assert guide.speed_limit_mps(30.0 - 1e-9, 1.5) == pytest.approx(0.0, abs=1e-3)  # stop at the goal


# -- limit shaping ------------------------------------------------------------------------------------------------


def _course_change(a: Vec, b: Vec) -> float:
    return abs((math.atan2(b[1], b[0]) - math.atan2(a[1], a[0]) + math.pi) % (2 * math.pi) - math.pi)


vectors = st.tuples(*(st.floats(-8.0, 8.0) for _ in range(3)))


def _within_limits(v: Vec, prev: Vec, max_speed: float, dv: float, turn: float, slope: float) -> None:
    assert float(np.linalg.norm(v)) <= max_speed + 1e-9
    assert float(np.linalg.norm(v - prev)) <= dv * (1 + 1e-6) + 1e-12
    assert abs(v[2]) <= slope * math.hypot(v[0], v[1]) + 1e-9
    if math.hypot(prev[0], prev[1]) >= 1e-3 and math.hypot(v[0], v[1]) >= 1e-3:
        assert _course_change(prev, v) <= turn + 1e-9


@settings(max_examples=400, deadline=None)
@given(want=vectors, prev=vectors, dt=st.floats(0.02, 0.2))
def test_shaped_velocity_is_within_every_limit(want: tuple[float, ...], prev: tuple[float, ...], dt: float) -> None:
    max_speed, accel, rate, slope = 4.5, 2.5, math.radians(80.0), math.tan(math.radians(40.0))
    previous = shape(np.array(prev), np.zeros(3), max_speed, 1e9, math.pi, slope)  # a previous command in limits
    v = shape(np.array(want), previous, max_speed, accel * dt, rate * dt, slope)
    _within_limits(v, previous, max_speed, accel * dt, rate * dt, slope)


def test_a_reversal_brakes_along_the_course_instead_of_circling() -> None:
    v = shape(np.array([-2.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), 4.5, 0.15, 0.07, 1.0)
    np.testing.assert_allclose(v, [1.85, 0.0, 0.0], atol=1e-12)


def test_no_climb_without_horizontal_motion() -> None:
    v = shape(np.array([0.0, 0.0, 2.0]), np.zeros(3), 4.5, 0.15, 0.07, 1.0)
    np.testing.assert_allclose(v, [0.0, 0.0, 0.0])


# -- the shield --------------------------------------------------------------------------------------------------


def _limits() -> ShieldLimits:
    return ShieldLimits(
        max_speed_mps=4.5,
        max_accel_mps2=2.5,
        yaw_rate_rad_s=math.radians(80),
        pitch_slope=0.9,
        static_need_m=0.47,
        fence_side_m=0.1,
        fence_top_m=0.55,
        fence_floor_m=0.05,
        dt_s=0.1,
        hold_s=0.5,
        horizon_s=2.0,
    )


def test_shield_keeps_a_safe_command_and_turns_away_from_a_wall() -> None:
    kinds, params, _ = pack_obstacles((Box(min_enu_m=(5.0, 0.0, 0.0), max_enu_m=(6.0, 20.0, 10.0)),))
    lower, upper = np.zeros(3), np.array([40.0, 20.0, 10.0])
    none = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    args = (kinds, params, lower, upper, _limits())
    p, v = np.array([2.0, 10.0, 3.0]), np.array([2.0, 0.0, 0.0])
    keep = shield(p, v, np.array([0.0, 2.0, 0.0]), *none, *args, check_static=True, check_dynamic=True, prefer_side=0)
    assert keep.index == 0
    p_near = np.array([3.8, 10.0, 3.0])  # 1.2 m from the wall at 2 m/s: flying on cannot stop in time
    turn = shield(p_near, v, v, *none, *args, check_static=True, check_dynamic=True, prefer_side=0)
    assert turn.index != 0 and turn.velocity_enu_mps[0] < 2.0


def test_shield_dodges_a_track_and_keeps_its_side() -> None:
    lower, upper = np.array([0.0, 0.0, 2.5]), np.array([40.0, 20.0, 3.6])  # no room to climb or descend
    empty = np.zeros(0, dtype=np.int64), np.zeros((0, 6))
    track = np.array([[6.0, 10.0, 3.0]]), np.array([[-2.0, 0.0, 0.0]]), np.array([1.0]), np.array([0.0])
    p, v = np.array([2.0, 10.0, 3.0]), np.array([2.0, 0.0, 0.0])
    args = (*empty, lower, upper, _limits())
    first = shield(p, v, v, *track, *args, check_static=True, check_dynamic=True, prefer_side=0)
    assert first.index != 0 and first.side != 0
    again = shield(p, v, v, *track, *args, check_static=True, check_dynamic=True, prefer_side=-first.side)
    assert again.side == -first.side  # hysteresis: the side chosen last is preferred
    off = shield(p, v, v, *track, *args, check_static=True, check_dynamic=False, prefer_side=0)
    assert off.index == 0


def test_shield_escapes_a_fast_mover_at_speed_when_the_wanted_velocity_is_slow() -> None:
    """Hovering is no defence against a fast mover: with the wanted velocity nearly zero, the fan scaled from it
    holds no way out, the escape set (courses x speeds up to the limit) does."""
    lower, upper = np.array([0.0, 0.0, 2.5]), np.array([40.0, 20.0, 3.6])  # no room to climb or descend
    empty = np.zeros(0, dtype=np.int64), np.zeros((0, 6))
    p, v = np.array([20.0, 10.0, 3.0]), np.zeros(3)
    track = np.array([[26.0, 10.0, 3.0]]), np.array([[-3.0, 0.0, 0.0]]), np.array([1.0]), np.array([0.2])
    want = np.array([0.1, 0.0, 0.0])
    choice = shield(p, v, want, *track, *empty, lower, upper, _limits(), check_static=True, check_dynamic=True,
                    prefer_side=0)  # fmt: skip
    assert choice.index != 0
    assert float(np.linalg.norm(choice.velocity_enu_mps)) >= 1.5  # away at speed, not a hover
    assert choice.margins[choice.index, 1] >= 0.0 and choice.margins[choice.index, 0] >= 0.0


def test_shield_escape_keeps_the_static_world() -> None:
    """A wall right beside the vehicle: the escape taken from a mover is one whose stop keeps r_safe."""
    kinds, params, _ = pack_obstacles((Box(min_enu_m=(0.0, 11.0, 0.0), max_enu_m=(40.0, 12.0, 10.0)),))
    lower, upper = np.array([0.0, 0.0, 2.5]), np.array([40.0, 20.0, 3.6])
    p, v = np.array([20.0, 10.0, 3.0]), np.zeros(3)
    track = np.array([[26.0, 10.0, 3.0]]), np.array([[-3.0, 0.0, 0.0]]), np.array([1.0]), np.array([0.2])
    choice = shield(p, v, np.array([0.1, 0.0, 0.0]), *track, kinds, params, lower, upper, _limits(),
                    check_static=True, check_dynamic=True, prefer_side=0)  # fmt: skip
    assert choice.margins[choice.index, 0] >= 0.0
    assert choice.velocity_enu_mps[1] <= 0.5  # not into the wall


# -- closed loop (perfect tracking of the command) -----------------------------------------------------------


def fly(
    scenario: Scenario,
    path: Vec,
    movers: list[tuple[Vec, Vec, float]],
    params: ApfParams,
    seconds: float = 40.0,
) -> tuple[ApfState, float, list[StepResult]]:
    """Fly the avoider with the vehicle following every command exactly; returns the final state, the smallest
    surface clearance to the movers (vehicle surface to mover surface) and every step's result."""
    world = ApfWorld.from_scenario(scenario)
    state = initial_state(path, scenario.vehicle, params)
    p, v = path[0].copy(), np.zeros(3)
    clearance, results = math.inf, []
    for k in range(int(seconds / DT)):
        t = k * DT
        rows = [(tuple(p0 + v0 * t), tuple(v0), r) for p0, v0, r in movers]
        result = step(state, own(p, v, t), tracks(*rows, t_s=t), world, params, t)  # type: ignore[arg-type]
        results.append(result)
        state = result.state
        if result.replan is not None:
            state, _ = replanned(state, replan(scenario, result.replan), t, params)
        v = result.command.vel_enu_mps
        p = p + v * DT
        for p0, v0, r in movers:
            clearance = min(clearance, float(np.linalg.norm(p0 + v0 * (t + DT) - p)) - r - scenario.vehicle.radius_m)
        if state.mode == ApfMode.DONE:
            break
    return state, clearance, results


@pytest.mark.parametrize("speed", [0.5, 2.0, 3.0])
def test_head_on_mover_is_avoided_and_the_goal_reached(speed: float) -> None:
    scenario = free_scenario()
    mover = (np.array([30.0, 10.0, 3.0]), np.array([-speed, 0.0, 0.0]), 0.5)
    state, clearance, _ = fly(scenario, STRAIGHT, [mover], ApfParams())
    assert state.mode == ApfMode.DONE
    assert clearance >= 0.2


def test_the_papers_position_only_repulsion_collides_head_on() -> None:
    scenario = free_scenario()
    mover = (np.array([30.0, 10.0, 3.0]), np.array([-2.0, 0.0, 0.0]), 0.5)
    params = ApfParams(repulsion="position", shield_dynamic=False, replan=False)
    _, clearance, _ = fly(scenario, STRAIGHT, [mover], params, seconds=15.0)
    assert clearance < 0.0


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_no_command_ever_exceeds_a_limit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scenario = free_scenario(max_speed_mps=float(rng.uniform(2.5, 6.0)), max_yaw_rate_dps=float(rng.uniform(30, 120)))
    movers = [
        (rng.uniform([5, 2, 1], [35, 18, 8]), rng.uniform(-2.5, 2.5, 3) * [1, 1, 0.2], float(rng.uniform(0.3, 1.0)))
        for _ in range(int(rng.integers(0, 8)))
    ]
    params = ApfParams()
    _, _, results = fly(scenario, STRAIGHT, movers, params, seconds=20.0)
    vehicle = scenario.vehicle
    max_speed = vehicle.max_speed_mps * params.speed_frac
    dv = vehicle.max_accel_mps2 * params.accel_frac * DT
    turn = math.radians(vehicle.max_yaw_rate_dps) * params.yaw_frac * DT
    slope = math.tan(math.radians(vehicle.max_pitch_deg)) * params.pitch_frac
    previous = np.zeros(3)
    for result in results:
        v = result.command.vel_enu_mps
        _within_limits(v, previous, max_speed, dv, turn, slope)
        pos = result.command.pos_enu_m
        assert np.all(pos >= 0.0) and pos[0] <= 40.0 and pos[1] <= 20.0 and pos[2] <= 10.0 - 0.5
        previous = v


# -- the state machine ---------------------------------------------------------------------------------------


def test_stale_own_state_holds_within_one_tick_and_recovers() -> None:
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    p, v = STRAIGHT[0].copy(), np.zeros(3)
    for k in range(60):
        result = step(state, own(p, v, k * DT), Tracks.empty(), world, params, k * DT)
        state, v = result.state, result.command.vel_enu_mps
        p = p + v * DT
    assert state.mode == ApfMode.TRACK and float(np.linalg.norm(v)) > 1.5
    frozen = own(p, v, 60 * DT)
    first_stale = 60 + math.floor(params.stale_after_s / DT) + 1
    for k in range(60, first_stale + 1):
        result = step(state, frozen, Tracks.empty(), world, params, k * DT)
        state = result.state
        assert (state.mode == ApfMode.HOLD) == (k == first_stale)
    assert any(e.kind == "hold" and "stale" in e.detail for e in result.events)
    assert float(np.linalg.norm(result.command.vel_enu_mps)) < float(np.linalg.norm(v))  # braking
    back = step(state, own(p, v, first_stale * DT + DT), Tracks.empty(), world, params, first_stale * DT + DT)
    assert back.state.mode == ApfMode.TRACK


def test_a_command_the_vehicle_did_not_follow_is_not_shaped_from() -> None:
    """The vehicle's course turns at the yaw rate at any speed above a creep: a command turned round while it
    was nearly stopped is not flown. The next command starts from what the vehicle does (a brake along its
    course), not from the command it did not fly (which would keep turning a course that never turned)."""
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    p = STRAIGHT[0] + np.array([5.0, 0.0, 0.0])
    state = replace(state, t_s=0.0, s_m=5.0, v_cmd=np.array([0.4, 0.0, 0.0]), p_ref=p.copy())
    creeping = np.array([-0.03, 0.0, 0.0])  # the vehicle still creeps the other way
    command = step(state, own(p, creeping, DT), Tracks.empty(), world, params, DT).command.vel_enu_mps
    dv = scenario.vehicle.max_accel_mps2 * params.accel_frac * DT
    assert float(np.linalg.norm(command - creeping)) <= dv + 1e-9
    assert float(np.linalg.norm(state.v_cmd - creeping)) > params.follow_tol_mps
    followed = step(state, own(p, np.array([0.35, 0.0, 0.0]), DT), Tracks.empty(), world, params, DT)
    assert float(np.linalg.norm(followed.command.vel_enu_mps - state.v_cmd)) <= dv + 1e-9  # within the tolerance


def test_done_at_the_goal() -> None:
    scenario = free_scenario()
    state, _, results = fly(scenario, STRAIGHT, [], ApfParams())
    assert state.mode == ApfMode.DONE
    assert float(np.linalg.norm(state.p_ref - STRAIGHT[-1])) <= ApfParams().goal_accept_m
    assert sum(e.kind == "done" for r in results for e in r.events) == 1
    assert not any(e.kind in ("stuck", "oscillation", "blocked") for r in results for e in r.events)


def test_pushed_off_the_end_of_the_path_it_flies_back_to_the_goal() -> None:
    """Beyond the path's end (the shield pushed it there) the guide's schedule is 0; the goal's own braking
    distance decides, so the vehicle does not hover 0.7 m from the goal for ever."""
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = replace(initial_state(STRAIGHT, scenario.vehicle, params), s_m=36.0)
    p, v = np.array([38.5, 10.5, 3.0]), np.zeros(3)
    for k in range(200):
        result = step(state, own(p, v, k * DT), Tracks.empty(), world, params, k * DT)
        state, v = result.state, result.command.vel_enu_mps
        p = p + v * DT
        if state.mode == ApfMode.DONE:
            break
    assert state.mode == ApfMode.DONE


def test_a_carrot_right_below_is_flown_to_not_hovered_at() -> None:
    """A wanted velocity straight down (the carrot right below the vehicle) is flattened to a hover by the climb
    limit, and the vehicle stalls there; ``_climbable`` gives it the horizontal speed it needs along the path."""
    from planners.apf import _climbable

    slope = 0.9
    down = np.array([0.0, 0.0, -0.48])
    assert float(np.linalg.norm(shape(down, np.zeros(3), 4.0, 0.2, 0.1, slope))) < 1e-9  # the stall
    tangent = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    fixed = _climbable(down, tangent, np.array([20.0, 0.0, -2.0]), slope)
    assert float(np.linalg.norm(fixed)) == pytest.approx(0.48)
    assert abs(fixed[2]) <= slope * math.hypot(fixed[0], fixed[1]) + 1e-9 and fixed[0] > 0.0 and fixed[2] < 0.0
    assert float(np.linalg.norm(shape(fixed, np.zeros(3), 4.0, 0.2, 0.1, slope))) > 0.1
    level = np.array([1.0, 0.5, 0.2])
    assert np.array_equal(_climbable(level, tangent, tangent, slope), level)  # within the slope: unchanged


def test_a_track_that_missed_its_report_grows_faster() -> None:
    from planners.apf import _seen

    params = ApfParams()
    rows = tracks(((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), 0.5), t_s=0.0)
    fresh, late = _seen(rows, params.report_age_s, params), _seen(rows, params.report_age_s + 0.5, params)
    grown = params.sigma_growth * 2.0 * 0.5
    assert late.sigma[0] - fresh.sigma[0] == pytest.approx(grown + params.stale_growth * 2.0 * 0.5)


def test_no_progress_is_stuck_and_asks_for_a_replan() -> None:
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    p = STRAIGHT[0].copy()
    asked = None
    for k in range(100):  # the vehicle never moves: no arc progress
        result = step(state, own(p, np.zeros(3), k * DT), Tracks.empty(), world, params, k * DT)
        state = result.state
        if result.replan is not None:
            asked = (k * DT, result)
            break
    assert asked is not None
    t_ask, result = asked
    assert params.stuck_window_s <= t_ask <= params.stuck_window_s + 0.2
    assert state.mode == ApfMode.STUCK and any(e.kind == "stuck" for e in result.events)
    assert result.replan is not None and result.replan.reason == "stuck"
    held, events = replanned(state, None, t_ask, params)
    assert held.mode == ApfMode.HOLD and events[0].kind == "replan_failed"
    retry = [step(held, own(p, np.zeros(3), t_ask + d), Tracks.empty(), world, params, t_ask + d) for d in (0.5, 1.0)]
    assert retry[0].replan is None and retry[1].replan is not None  # retried after hold_retry_s


def test_oscillation_across_the_path_is_detected() -> None:
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    found = None
    for k in range(120):
        t = k * DT
        p = np.array([2.0 + 0.6 * t, 10.0 + 0.4 * math.sin(2 * math.pi * 0.8 * t), 3.0])  # zig-zag, slow progress
        result = step(state, own(p, np.array([0.6, 0.0, 0.0]), t), Tracks.empty(), world, params, t)
        state = result.state
        if any(e.kind == "oscillation" for e in result.events):
            found = t
            break
        if result.replan is not None:
            state, _ = replanned(state, STRAIGHT, t, params)
    assert found is not None and found <= params.stuck_window_s + params.osc_window_s


def test_a_hovering_track_on_the_path_blocks_it_and_the_replan_goes_around() -> None:
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    blocker = tracks(((9.0, 10.0, 3.0), (0.0, 0.0, 0.0), 1.0))
    result = step(state, own(STRAIGHT[0], np.zeros(3), 0.0), blocker, world, params, 0.0)
    assert result.replan is not None and result.replan.reason == "blocked"
    assert result.state.mode == ApfMode.REPLAN
    sphere = result.replan.spheres[0]
    np.testing.assert_allclose(sphere[:3], [9.0, 10.0, 3.0])
    assert sphere[3] >= 1.0
    path = replan(scenario, result.replan)
    assert path is not None
    np.testing.assert_allclose(path[0], result.replan.start_enu_m)
    samples = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(path)])
    gap = np.linalg.norm(samples - sphere[:3], axis=1) - sphere[3]
    assert gap.min() >= scenario.vehicle.r_safe_m - 1e-6
    state, events = replanned(result.state, path, 0.0, params)
    assert state.mode == ApfMode.TRACK and state.path_version == 1 and events[0].kind == "replan_ok"


def test_a_track_we_would_only_follow_blocks_the_path() -> None:
    """A track ahead going our way at 0.7 m/s (cruise 2): the field alone would follow it to the goal."""
    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    ahead = tracks(((8.0, 10.0, 3.0), (0.7, 0.0, 0.0), 0.5))
    result = step(state, own(STRAIGHT[0], np.array([2.0, 0.0, 0.0]), 0.0), ahead, world, params, 0.0)
    assert result.replan is not None and result.replan.reason == "blocked"
    for fast_or_across in (((8.0, 10.0, 3.0), (1.8, 0.0, 0.0), 0.5), ((8.0, 10.0, 3.0), (0.0, 0.7, 0.0), 0.5)):
        other = step(
            state, own(STRAIGHT[0], np.array([2.0, 0.0, 0.0]), 0.0), tracks(fast_or_across), world, params, 0.0
        )
        assert other.replan is None  # as fast as we are, or a crosser: the field handles it


def test_replan_falls_back_to_the_core_spheres_then_to_the_static_world() -> None:
    corridor = load_scenario(
        {"format": "msf-scenario/1", "bounds": {"min": [0, 0, 0], "max": [30, 4, 4]}, "start": [2, 2, 2],
         "goal": [28, 2, 2], "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0}}
    )  # fmt: skip
    line = np.array([[2.0, 2.0, 2.0], [28.0, 2.0, 2.0]])
    start, goal = np.array([2.0, 2.0, 2.0]), np.array([28.0, 2.0, 2.0])
    request = ReplanRequest(start_enu_m=start, goal_enu_m=goal, spheres=np.array([[15.0, 2.0, 2.0, 3.0]]),
                            reason="blocked", core_spheres=np.array([[15.0, 0.8, 2.0, 0.6]]))  # fmt: skip
    around = replan(corridor, request)  # the 3 m sphere closes the 4 m corridor; its 0.6 m core does not
    assert around is not None
    samples = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(around)])
    assert (np.linalg.norm(samples - [15.0, 0.8, 2.0], axis=1) - 0.6).min() >= 0.5 - 1e-6
    closed = replace(request, core_spheres=np.array([[15.0, 2.0, 2.0, 2.5]]))
    straight = replan(corridor, closed)  # neither leaves a way: the static world alone (the field avoids it)
    assert straight is not None
    np.testing.assert_allclose(straight[[0, -1]], line)


def test_replan_resumes_the_current_path_when_the_planner_finds_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    import planners.apf_replan as apf_replan
    from planners.pipeline import PlanStatus

    scenario = free_scenario()
    world, params = ApfWorld.from_scenario(scenario), ApfParams()
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    blocker = tracks(((9.0, 10.0, 3.0), (0.0, 0.0, 0.0), 1.0))
    result = step(state, own(np.array([4.0, 10.3, 3.0]), np.zeros(3), 0.0), blocker, world, params, 0.0)
    assert result.replan is not None
    np.testing.assert_allclose(result.replan.resume_enu_m[-1], STRAIGHT[-1])
    assert result.replan.resume_enu_m[0][0] == pytest.approx(4.0, abs=0.1)  # from the vehicle's arc on

    class Failed:
        status, violations = PlanStatus.NO_PATH, ()

    monkeypatch.setattr(apf_replan, "plan", lambda *_args: Failed())  # a pocket the lattice cannot leave
    path = replan(scenario, result.replan)
    assert path is not None
    np.testing.assert_allclose(path[0], result.replan.start_enu_m)
    np.testing.assert_allclose(path[1:], result.replan.resume_enu_m)
    walled = replace(scenario, obstacles=(Box(min_enu_m=(3.0, 10.1, 0.0), max_enu_m=(5.0, 10.2, 10.0)),))
    assert replan(walled, result.replan) is None  # the way back to the path crosses a wall: HOLD


def test_replan_survives_a_planner_that_raises_on_a_degenerate_problem(monkeypatch: pytest.MonkeyPatch) -> None:
    """The planner's smoothing divided by a zero-length leg for one re-plan start (avoid-bench, fixture run):
    that problem counts as failed and the next one (the tracks at their own size, ...) is tried."""
    import planners.apf_replan as apf_replan

    scenario = free_scenario()
    real, calls = apf_replan.plan, []

    def flaky(problem: Scenario, planner: str) -> Any:
        calls.append(len(problem.obstacles))
        if len(calls) == 1:
            raise ZeroDivisionError("float division by zero")
        return real(problem, planner)

    monkeypatch.setattr(apf_replan, "plan", flaky)
    spheres, core = np.array([[20.0, 10.0, 3.0, 1.0]]), np.array([[20.0, 10.0, 3.0, 0.5]])
    request = ReplanRequest(
        start_enu_m=STRAIGHT[0], goal_enu_m=STRAIGHT[-1], spheres=spheres, reason="blocked", core_spheres=core
    )
    path = replan(scenario, request)
    assert path is not None and len(calls) == 2
    np.testing.assert_allclose(path[[0, -1]], STRAIGHT)


def test_replan_from_a_start_wedged_in_a_narrow_gap() -> None:
    """The vehicle 0.49 m from one wall of a 1.02 m gap (r_safe 0.5): the start is pushed to where the plan is
    valid (the gap's middle), and the path begins at the vehicle."""
    walls = [{"type": "box", "min": [10, 0, 0], "max": [11, 4.49, 6]},
             {"type": "box", "min": [10, 5.51, 0], "max": [11, 10, 6]}]  # fmt: skip
    scenario = load_scenario(
        {"format": "msf-scenario/1", "bounds": {"min": [0, 0, 0], "max": [20, 10, 6]}, "start": [2, 5, 3],
         "goal": [18, 5, 3], "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0}, "obstacles": walls}
    )  # fmt: skip
    wedged = np.array([10.5, 4.98, 3.0])
    request = ReplanRequest(start_enu_m=wedged, goal_enu_m=np.array([18.0, 5.0, 3.0]), spheres=np.zeros((0, 4)),
                            reason="stuck")  # fmt: skip
    path = replan(scenario, request)
    assert path is not None
    np.testing.assert_allclose(path[0], wedged)
    assert abs(path[1][1] - 5.0) < 0.01 and path[1][0] == pytest.approx(10.5, abs=0.01)


def _path_clearance(scenario: Scenario, path: Vec) -> float:
    from planners.world_kernels import min_segment_clearance

    kinds, params, aabbs = pack_obstacles(scenario.obstacles)
    return float(min_segment_clearance(np.ascontiguousarray(path), kinds, params, aabbs)[0])


def test_a_replan_keeps_the_wider_clearance_where_there_is_room_and_r_safe_where_not() -> None:
    pillar = replace(free_scenario(), obstacles=(Box(min_enu_m=(19.0, 9.0, 0.0), max_enu_m=(21.0, 11.0, 10.0)),))
    request = ReplanRequest(start_enu_m=STRAIGHT[0], goal_enu_m=STRAIGHT[-1], spheres=np.zeros((0, 4)),
                            reason="stuck")  # fmt: skip
    tight = replan(pillar, request)
    wide = replan(pillar, replace(request, clearance_m=0.1))
    assert tight is not None and wide is not None
    r_safe = pillar.vehicle.r_safe_m
    assert _path_clearance(pillar, tight) < r_safe + 0.05  # the planner's path hugs r_safe round the pillar
    assert _path_clearance(pillar, wide) >= r_safe + 0.1 - 1e-6
    # a 1.02 m gap (r_safe 0.5) is the only way: no path keeps 0.6 m, the re-plan keeps r_safe through it
    walls = (Box(min_enu_m=(10.0, 0.0, 0.0), max_enu_m=(11.0, 9.49, 10.0)),
             Box(min_enu_m=(10.0, 10.51, 0.0), max_enu_m=(11.0, 20.0, 10.0)))  # fmt: skip
    gap = replace(free_scenario(), obstacles=walls)
    through = replan(gap, replace(request, clearance_m=0.1))
    assert through is not None and _path_clearance(gap, through) >= r_safe - 1e-6
    np.testing.assert_allclose(through[[0, -1]], STRAIGHT)
    with pytest.raises(ValueError, match="replan_clearance_m"):
        ApfParams(replan_clearance_m=math.nan)


def test_replans_are_rate_limited() -> None:
    scenario = free_scenario()
    world = ApfWorld.from_scenario(scenario)
    params = ApfParams(replan_per_minute=2)
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    blocker = tracks(((9.0, 10.0, 3.0), (0.0, 0.0, 0.0), 1.0))
    asked = []
    for k in range(60):
        t = k * DT
        result = step(state, own(STRAIGHT[0], np.zeros(3), t), blocker, world, params, t)
        state = result.state
        if result.replan is not None:
            asked.append(t)
            state, _ = replanned(state, STRAIGHT, t, params)  # a "new" path that is still blocked
    assert len(asked) == 2 and asked[1] - asked[0] >= params.replan_interval_s - 1e-9
    assert state.mode != ApfMode.HOLD  # the budget is spent: the field keeps flying without re-plans


def test_a_replan_whose_path_was_followed_leaves_the_budget() -> None:
    scenario = free_scenario()
    world = ApfWorld.from_scenario(scenario)
    params = ApfParams(replan_per_minute=2)
    state = initial_state(STRAIGHT, scenario.vehicle, params)
    blocker = tracks(((12.0, 10.0, 3.0), (0.0, 0.0, 0.0), 1.0))
    asked: list[float] = []

    def fly(state: ApfState, x: float, t0: float, t1: float) -> ApfState:
        for k in range(round((t1 - t0) / DT)):
            t = t0 + k * DT
            result = step(state, own(np.array([x, 10.0, 3.0]), np.zeros(3), t), blocker, world, params, t)
            state = result.state
            if result.replan is not None:
                asked.append(t)
                # a "new" path from the vehicle that is still blocked
                state, _ = replanned(state, np.array([[x, 10.0, 3.0], STRAIGHT[1]]), t, params)
        return state

    state = fly(state, 2.0, 0.0, 3.0)
    assert len(asked) == 2 and not state.replan_refunded  # spent, nothing followed
    # the vehicle follows the last path for less than replan_refund_m: still spent
    state = fly(state, 2.0 + 0.5 * params.replan_refund_m, 3.0, 4.0)
    assert len(asked) == 2
    # ... and then beyond it: that re-plan is off the budget, one more may be asked (once)
    state = fly(state, 2.0 + 1.2 * params.replan_refund_m, 4.0, 8.0)
    assert len(asked) == 3 and asked[-1] == pytest.approx(4.0)
    assert state.replan_refunded == (asked[1],)
    with pytest.raises(ValueError, match="replan_refund_m"):
        ApfParams(replan_refund_m=-1.0)


def test_params_name_the_bad_field() -> None:
    with pytest.raises(ValueError, match="repulsion"):
        ApfParams(repulsion="magnetic")
    with pytest.raises(ValueError, match="d0_m"):
        ApfParams(d0_m=0.0)
    with pytest.raises(ValueError, match="accel_frac"):
        replace(ApfParams(), accel_frac=1.5)
