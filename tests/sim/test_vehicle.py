"""The pure vehicle model never exceeds a limit, whatever it is asked (including hostile input)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.vehicle import Command, VehicleParams, VehicleState, step

PARAMS = VehicleParams(
    max_speed_mps=5.0, max_accel_mps2=3.0, max_yaw_rate_rad_s=math.radians(90), max_pitch_rad=math.radians(45)
)
DT = 0.01


def _airborne(height_m: float = 5.0) -> VehicleState:
    return VehicleState(pos_ned_m=(0.0, 0.0, -height_m), armed=True, landed=False)


def _check(before: VehicleState, after: VehicleState, vertical_ok: bool, params: VehicleParams = PARAMS) -> None:
    v0, v1 = np.array(before.vel_ned_mps), np.array(after.vel_ned_mps)
    assert all(math.isfinite(x) for x in (*after.pos_ned_m, *after.vel_ned_mps, after.yaw_rad, after.yaw_rate_rad_s))
    assert np.linalg.norm(v1) <= params.max_speed_mps * (1 + 1e-9)
    was_within_pitch = vertical_ok or abs(v0[2]) <= params.pitch_slope * math.hypot(v0[0], v0[1]) * (1 + 1e-9)
    if was_within_pitch:  # leaving a vertical phase with vertical speed, the pitch limit wins (documented)
        assert np.linalg.norm(v1 - v0) <= params.max_accel_mps2 * DT * (1 + 1e-6)
    assert abs(after.yaw_rate_rad_s) <= params.max_yaw_rate_rad_s * (1 + 1e-9)
    assert after.pos_ned_m[2] <= 0.0  # never below the floor
    if not vertical_ok:
        assert abs(v1[2]) <= params.pitch_slope * math.hypot(v1[0], v1[1]) * (1 + 1e-9) + 1e-12
    h0, h1 = math.hypot(v0[0], v0[1]), math.hypot(v1[0], v1[1])
    if h0 > 1e-3 and h1 > 1e-3:
        turn = abs((math.atan2(v1[1], v1[0]) - math.atan2(v0[1], v0[0]) + math.pi) % (2 * math.pi) - math.pi)
        assert turn <= params.max_yaw_rate_rad_s * DT * (1 + 1e-9)
    np.testing.assert_allclose(
        np.array(after.pos_ned_m) - np.array(before.pos_ned_m), v1 * DT, atol=1e-9
    ) if after.pos_ned_m[2] < 0 else None


def test_accelerates_within_limits_to_max_speed() -> None:
    state = _airborne()
    command = Command(vel_ned_mps=(100.0, 0.0, 0.0), armed=True)
    for _ in range(300):
        new = step(state, command, DT, PARAMS)
        _check(state, new, False)
        state = new
    assert math.hypot(*state.vel_ned_mps[:2]) == pytest.approx(5.0)


def test_vertical_request_outside_takeoff_gives_no_climb() -> None:
    state = _airborne()
    for _ in range(100):
        state = step(state, Command(vel_ned_mps=(0.0, 0.0, -3.0), armed=True), DT, PARAMS)
    assert state.pos_ned_m[2] == -5.0
    state = _airborne()
    for _ in range(100):
        state = step(state, Command(vel_ned_mps=(0.0, 0.0, -3.0), vertical_ok=True, armed=True), DT, PARAMS)
    assert state.pos_ned_m[2] < -5.5


def test_reversal_turns_slowly_and_heading_follows() -> None:
    state = VehicleState(
        pos_ned_m=(0.0, 0.0, -5.0), vel_ned_mps=(0.0, 4.0, 0.0), yaw_rad=math.pi / 2, armed=True, landed=False
    )
    for _ in range(600):
        new = step(state, Command(vel_ned_mps=(0.0, -4.0, 0.0), armed=True), DT, PARAMS)
        _check(state, new, False)
        state = new
    assert state.vel_ned_mps[1] == pytest.approx(-4.0)
    assert state.yaw_rad == pytest.approx(-math.pi / 2, abs=1e-6)


def test_landed_and_disarmed_stays_put() -> None:
    state = VehicleState()
    after = step(state, Command(vel_ned_mps=(3.0, 3.0, -3.0), armed=False), DT, PARAMS)
    assert after.pos_ned_m == (0.0, 0.0, 0.0) and after.landed
    after = step(state, Command(vel_ned_mps=(3.0, 0.0, 1.0), armed=True), DT, PARAMS)
    assert after.pos_ned_m == (0.0, 0.0, 0.0)


def test_touchdown_when_landing() -> None:
    state = VehicleState(pos_ned_m=(0.0, 0.0, -0.05), armed=True, landed=False)
    for _ in range(100):
        state = step(state, Command(vel_ned_mps=(0.0, 0.0, 0.7), vertical_ok=True, armed=True), DT, PARAMS)
    assert state.landed and state.pos_ned_m[2] == 0.0 and state.vel_ned_mps == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("velocity", "vertical_ok"),
    [((0.0, 0.0, 1e30), True), ((0.0, 4.0, 4.0), False), ((3.0, -2.0, 5.0), True), ((0.0, 1e30, 1e30), False)],
)
def test_a_dive_into_the_floor_brakes_and_touches_down_within_the_limits(
    velocity: tuple[float, float, float], vertical_ok: bool
) -> None:
    """Whatever is commanded (here: straight down, or diving, into the ground), the ground never stops the vehicle
    harder than the acceleration limit: it brakes first and touches at a sink rate below ``max_accel * dt``."""
    state = _airborne(3.0)
    command = Command(vel_ned_mps=velocity, vertical_ok=vertical_ok, armed=True)
    fastest_sink = 0.0
    for _ in range(1500):
        new = step(state, command, DT, PARAMS)
        _check(state, new, vertical_ok)
        fastest_sink = max(fastest_sink, new.vel_ned_mps[2])
        if new.pos_ned_m[2] == 0.0:
            assert state.vel_ned_mps[2] < PARAMS.max_accel_mps2 * DT  # the sink rate at contact
            break
        state = new
    else:
        raise AssertionError(f"never reached the floor: {state}")
    assert fastest_sink > 1.0  # it did dive fast before braking


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="dt_s"):
        step(VehicleState(), Command(), 0.0, PARAMS)
    with pytest.raises(ValueError, match="max_speed_mps"):
        VehicleParams(max_speed_mps=-1, max_accel_mps2=1, max_yaw_rate_rad_s=1, max_pitch_rad=0.5)
    with pytest.raises(ValueError, match="battery_frac"):
        VehicleState(battery_frac=2.0)


_component = st.one_of(
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e308, -1e308]),
)
_command = st.builds(
    Command,
    vel_ned_mps=st.tuples(_component, _component, _component),
    vertical_ok=st.booleans(),
    yaw_rad=st.one_of(st.none(), _component),
    armed=st.just(True),
)


@settings(max_examples=150, deadline=None)
@given(
    commands=st.lists(st.tuples(_command, st.integers(min_value=1, max_value=40)), min_size=1, max_size=12),
    height_m=st.sampled_from([5.0, 1.0, 0.2, 0.02]),
)
def test_hostile_command_sequences_never_break_a_limit(commands: list[tuple[Command, int]], height_m: float) -> None:
    state = _airborne(height_m)
    for command, repeat in commands:
        for _ in range(repeat):
            new = step(state, command, DT, PARAMS)
            _check(state, new, command.vertical_ok)
            state = new
