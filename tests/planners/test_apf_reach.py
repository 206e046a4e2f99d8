"""Turn-aware reach of the tracks (``planners.apf_reach``) and the shield's capped, faster-growing tubes."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.apf import ApfParams
from planners.apf_kernels import dynamic_margins, violation_times
from planners.apf_reach import TurnMemory, reach_growth, update_turns
from planners.apf_shield import ShieldLimits, _escape_set, candidates, shield

DECAY = 3.0
HI = math.radians(60.0)


def _vel(course_deg: float, speed: float = 2.0) -> np.ndarray:
    c = math.radians(course_deg)
    return np.array([[speed * math.cos(c), speed * math.sin(c), 0.0]])


def _see(memory: TurnMemory | None, t: float, course_deg: float, speed: float = 2.0) -> TurnMemory:
    return update_turns(memory, ("a",), np.array([t]), _vel(course_deg, speed), decay_s=DECAY, initial_rad_s=HI)


def test_a_new_track_counts_as_turning() -> None:
    memory = _see(None, 0.0, 30.0)
    assert memory.rate_rad_s[0] == pytest.approx(HI)


def test_a_straight_track_is_trusted_again_and_a_turn_is_remembered() -> None:
    memory = _see(None, 0.0, 30.0)
    for k in range(1, 13):  # 6 s of reports at 2 Hz on one course
        memory = _see(memory, 0.5 * k, 30.0)
    assert memory.rate_rad_s[0] == pytest.approx(HI * math.exp(-6.0 / DECAY))
    memory = _see(memory, 6.5, 120.0)  # 90 deg in 0.5 s
    assert memory.rate_rad_s[0] == pytest.approx(math.radians(90.0) / 0.5)
    again = _see(memory, 7.0, 120.0)
    assert again.rate_rad_s[0] == pytest.approx(math.radians(180.0) * math.exp(-0.5 / DECAY))


def test_no_new_report_changes_nothing() -> None:
    memory = _see(_see(None, 0.0, 0.0), 0.5, 10.0)
    same = _see(memory, 0.5, 10.0)
    assert same.rate_rad_s[0] == memory.rate_rad_s[0] and same.t_s[0] == 0.5


def test_a_course_wraps_round_north() -> None:
    memory = _see(_see(None, 0.0, 179.0), 0.5, -179.0)  # 2 deg, not 358
    assert memory.rate_rad_s[0] == pytest.approx(max(HI * math.exp(-0.5 / DECAY), math.radians(2.0) / 0.5))


def test_a_hovering_track_has_no_course_to_turn() -> None:
    memory = _see(None, 0.0, 0.0, speed=0.1)
    memory = _see(memory, 0.5, 170.0, speed=0.1)
    assert memory.rate_rad_s[0] == pytest.approx(HI * math.exp(-0.5 / DECAY))


def test_tracks_are_matched_by_id_and_forgotten_when_gone() -> None:
    ids = ("a", "b")
    vel = np.vstack([_vel(0.0), _vel(90.0)])
    first = update_turns(None, ids, np.zeros(2), vel, decay_s=DECAY, initial_rad_s=0.0)
    vel2 = np.vstack([_vel(0.0), _vel(45.0), _vel(0.0)])
    second = update_turns(first, ("c", "b", "a"), np.array([0.5, 0.5, 0.5]), vel2, decay_s=DECAY, initial_rad_s=HI)
    assert second.ids == ("c", "b", "a")
    assert second.rate_rad_s[0] == pytest.approx(HI)  # new
    assert second.rate_rad_s[1] == pytest.approx(math.radians(45.0) / 0.5)
    assert second.rate_rad_s[2] == pytest.approx(0.0)


def test_reach_growth_scales_with_speed_and_the_turn_rate() -> None:
    lo, hi = math.radians(25.0), math.radians(60.0)
    rates = np.array([0.0, lo, 0.5 * (lo + hi), hi, 10.0])
    out = reach_growth(np.full(5, 2.0), rates, 1.0, lo, hi)
    assert out.tolist() == pytest.approx([0.0, 0.0, 1.0, 2.0, 2.0])
    assert reach_growth(np.array([3.0]), np.array([hi]), 0.5, lo, hi)[0] == pytest.approx(1.5)


@settings(max_examples=60, deadline=None)
@given(
    courses=st.lists(st.floats(-720.0, 720.0), min_size=2, max_size=12),
    gaps=st.lists(st.floats(0.05, 4.0), min_size=12, max_size=12),
)
def test_the_rate_is_finite_non_negative_and_bounded_by_the_largest_jump(
    courses: list[float], gaps: list[float]
) -> None:
    memory, t, bound = _see(None, 0.0, courses[0]), 0.0, HI
    for course, gap, before in zip(courses[1:], gaps, courses, strict=False):
        t += gap
        memory = _see(memory, t, course)
        turn = abs((math.radians(course - before) + math.pi) % (2.0 * math.pi) - math.pi)
        bound = max(bound, turn / gap if gap <= 3.0 else 0.0)
        rate = float(memory.rate_rad_s[0])
        assert math.isfinite(rate) and 0.0 <= rate <= bound + 1e-9


def test_the_tube_stops_growing_after_the_cap() -> None:
    """A track parked 3 m ahead of a hovering vehicle: its tube grows 1 m/s; the least margin over a 2 s horizon
    is 3 - 1 - 2 = 0 without a cap, 3 - 1 - 0.5 with a 0.5 s cap."""
    p0, v0, cand = np.zeros(3), np.zeros(3), np.zeros((1, 3))
    limits = np.array([5.0, 3.0, 1.5, 1.0, 0.5, 0.1, 0.5, 0.05])
    track = (np.array([[3.0, 0.0, 0.0]]), np.zeros((1, 3)), np.array([1.0]), np.array([1.0]))
    plain = dynamic_margins(p0, v0, cand, limits, *track, np.array([0.1, 0.5, 2.0, 0.2]))
    capped = dynamic_margins(p0, v0, cand, limits, *track, np.array([0.1, 0.5, 2.0, 0.2, 0.5]))
    assert plain[0] == pytest.approx(0.0, abs=1e-9)
    assert capped[0] == pytest.approx(1.5, abs=1e-9)


def test_params_check_the_turn_fields() -> None:
    with pytest.raises(ValueError, match="turn_rate_hi_dps"):
        ApfParams(turn_rate_lo_dps=50.0, turn_rate_hi_dps=40.0)
    with pytest.raises(ValueError, match="turn_grow"):
        ApfParams(turn_grow=-1.0)
    with pytest.raises(ValueError, match="reach_cap_s"):
        ApfParams(reach_cap_s=0.0)


def test_violation_times_rank_an_escape_above_a_hover() -> None:
    """A fast mover coming head-on: hovering enters its tube sooner than flying away from it, and a candidate
    that never enters it within the horizon gets ``inf``."""
    p0, v0 = np.zeros(3), np.zeros(3)
    limits = np.array([5.0, 3.0, 1.5, 1.0, 0.5, 0.1, 0.5, 0.05])
    track = (np.array([[6.0, 0.0, 0.0]]), np.array([[-3.0, 0.0, 0.0]]), np.array([1.0]), np.array([0.0]))
    cands = np.array([[0.0, 0.0, 0.0], [-4.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    times = violation_times(p0, v0, cands, limits, *track, np.array([0.1, 0.5, 2.0, 0.2]))
    assert times[0] == pytest.approx(1.7, abs=1e-9)  # 6 - 3 t < 1
    assert times[1] > times[0]
    assert times[2] == math.inf  # sideways at speed: out of its way before it arrives


def test_with_nothing_safe_the_shield_takes_the_latest_violation() -> None:
    """A fast mover from behind and a wide, uncertain tube ahead: no candidate is safe over the horizon. By
    margin the shield weighs the far tube as much as the near mover; by time it takes the candidate that stays
    out of every tube longest."""
    lower, upper = np.array([0.0, 0.0, 2.5]), np.array([40.0, 20.0, 3.6])
    empty = np.zeros(0, dtype=np.int64), np.zeros((0, 6))
    p, v, want = np.array([20.0, 10.0, 3.0]), np.zeros(3), np.array([0.1, 0.0, 0.0])
    pos = np.array([[16.0, 10.0, 3.0], [20.0, 16.0, 3.0], [26.0, 10.0, 3.0], [14.0, 4.0, 3.0]])
    vel = np.array([[3.0, 0.0, 0.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    need, grow = np.array([1.0, 1.0, 1.0, 1.0]), np.array([0.3, 4.0, 4.0, 4.0])
    base = ShieldLimits(
        max_speed_mps=4.5, max_accel_mps2=2.5, yaw_rate_rad_s=math.radians(80), pitch_slope=0.9,
        static_need_m=0.47, fence_side_m=0.1, fence_top_m=0.55, fence_floor_m=0.05, dt_s=0.1, hold_s=0.5,
        horizon_s=2.0,
    )  # fmt: skip
    args = (pos, vel, need, grow, *empty, lower, upper)
    by_margin = shield(p, v, want, *args, base, check_static=True, check_dynamic=True, prefer_side=0)
    late = shield(p, v, want, *args, replace(base, latest_violation=True), check_static=True, check_dynamic=True,
                  prefer_side=0)  # fmt: skip
    fan, _, _ = candidates(want, base.max_speed_mps, base.pitch_slope)
    esc, _, _ = _escape_set(want, v, base.max_speed_mps, base.pitch_slope)
    every = np.ascontiguousarray(np.vstack((fan, esc)))
    timing = np.array([0.1, 0.5, 2.0, 0.0])
    times = violation_times(p, v, every, base.limits_array(), pos, vel, need, grow, timing)
    assert np.all(np.isfinite(times))  # nothing safe
    chosen = violation_times(p, v, late.velocity_enu_mps[None, :], base.limits_array(), pos, vel, need, grow, timing)
    assert chosen[0] == pytest.approx(float(np.max(times)))
    other = violation_times(p, v, by_margin.velocity_enu_mps[None, :], base.limits_array(), pos, vel, need, grow,
                            timing)  # fmt: skip
    assert chosen[0] >= other[0]


def _fly_beside_a_jittering_mover(params: ApfParams, seconds: float = 3.0, wall: bool = False) -> float:
    """Perfect tracking along a straight path with a 2 m/s mover 7 m to the side that reverses every report;
    returns the largest commanded speed."""
    from planners import load_scenario
    from planners.apf import ApfWorld, OwnState, Tracks, initial_state, step

    scenario = load_scenario(
        {
            "format": "msf-scenario/1", "name": "free", "bounds": {"min": [0, 0, 0], "max": [40, 20, 10]},
            "start": [2, 10, 3], "goal": [38, 10, 3], "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0},
            "vehicle": {}, "obstacles": [{"type": "box", "min": [0, 5, 0], "max": [40, 8.8, 10]}] if wall else [],
        }
    )  # fmt: skip
    path = np.array([[2.0, 10.0, 3.0], [38.0, 10.0, 3.0]])
    world = ApfWorld.from_scenario(scenario)
    state = initial_state(path, scenario.vehicle, params)
    p, v, fastest = path[0].copy(), np.zeros(3), 0.0
    for k in range(round(seconds / 0.05)):
        t = 0.05 * k
        report = 0.5 * math.floor(t / 0.5)
        sign = 1.0 if round(report / 0.5) % 2 == 0 else -1.0
        seen = Tracks(
            ids=("m",), pos_enu_m=np.array([[6.0 + 0.5 * sign, 17.0, 3.0]]), vel_enu_mps=np.array([[2.0 * sign, 0, 0]]),
            radius_m=np.array([0.5]), t_s=np.array([report]),
        )  # fmt: skip
        result = step(state, OwnState(pos_enu_m=p, vel_enu_mps=v, t_s=t), seen, world, params, t)
        state, v = result.state, result.command.vel_enu_mps
        p = p + v * 0.05
        fastest = max(fastest, float(np.linalg.norm(v)))
    return fastest


def test_hurry_flies_faster_beside_a_mover_seen_turning_and_only_when_asked() -> None:
    cruise = 2.0
    assert _fly_beside_a_jittering_mover(ApfParams(hurry_frac=0.0)) <= cruise + 1e-6
    hurried = _fly_beside_a_jittering_mover(ApfParams(hurry_frac=0.7))  # 3.5 m/s of 5
    assert 3.0 < hurried <= 3.5 + 1e-6


def test_hurry_only_where_no_solid_is_near() -> None:
    """A wall 1.2 m beside the path (r_safe 0.5): ``hurry_static_m`` 1.0 keeps cruise there, 0.5 hurries."""
    cruise = 2.0
    assert _fly_beside_a_jittering_mover(ApfParams(hurry_frac=0.7, hurry_static_m=1.0), wall=True) <= cruise + 1e-6
    assert 3.0 < _fly_beside_a_jittering_mover(ApfParams(hurry_frac=0.7, hurry_static_m=0.5), wall=True) <= 3.5 + 1e-6
