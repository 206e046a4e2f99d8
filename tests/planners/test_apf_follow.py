"""The shield's static rollouts: the supporting-plane step bound, the approach lag and the path-following stop."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from planners.apf_field import make_guide
from planners.apf_follow import follow_margins
from planners.apf_kernels import static_margins
from planners.apf_shield import ShieldLimits, shield
from planners.geometry import pack_obstacles
from planners.scenario import Box, Cylinder

Vec = npt.NDArray[np.float64]
R_SAFE = 0.5
NEED = R_SAFE - 0.04
LOWER, UPPER = np.zeros(3), np.array([40.0, 40.0, 10.0])


def _limits_array() -> Vec:
    # speed 2.5, accel 2.55 (3 * 0.85), course rate 1.33 rad/s, climb slope 0.9, the static need, fence margins
    return np.array([2.5, 2.55, math.radians(90.0) * 0.85, 0.9, NEED, 0.1, 0.55, 0.05])


def _timing(lag_s: float = 0.0) -> Vec:
    return np.array([0.1, 0.1, 2.0, lag_s])


def _wall() -> tuple[npt.NDArray[np.int64], Vec]:
    kinds, params, _ = pack_obstacles((Box(min_enu_m=(0.0, 20.0, 0.0), max_enu_m=(40.0, 21.0, 10.0)),))
    return kinds, params


def test_flying_along_a_wall_at_r_safe_is_safe_at_speed() -> None:
    """The path runs at r_safe beside a wall: flying along it at 2 m/s keeps the need. The half-step Lipschitz
    bound took 0.05 s x speed (10 cm at 2 m/s) off every sample and judged it unsafe above 0.8 m/s."""
    kinds, params = _wall()
    p, v = np.array([5.0, 20.0 - R_SAFE, 3.0]), np.array([2.0, 0.0, 0.0])
    margin = static_margins(p, v, v[None, :], _limits_array(), kinds, params, LOWER, UPPER, _timing())[0]
    assert margin == pytest.approx(R_SAFE - NEED, abs=1e-6)


def test_a_step_closing_on_the_fence_counts_the_lag() -> None:
    """As on a solid: flying at a side of the bounds counts the lag's distance nearer, flying along it nothing
    (a T5 flight drifted through the fence braking late behind its commands, the margin 0.1 m)."""
    kinds, params, _ = pack_obstacles(())
    lim = _limits_array()  # the fence's side margin 0.1 m
    args = (lim, kinds, params, LOWER, UPPER)
    p, at = np.array([20.0, 3.0, 3.0]), np.array([0.0, -2.0, 0.0])
    plain = static_margins(p, at, at[None, :], *args, _timing(0.0))[0]
    lagged = static_margins(p, at, at[None, :], *args, _timing(0.2))[0]
    assert plain - 0.2 * 2.0 - 1e-9 <= lagged < plain - 0.01
    along = np.array([2.0, 0.0, 0.0])
    q = np.array([20.0, 0.6, 3.0])
    assert static_margins(q, along, along[None, :], *args, _timing(0.2))[0] == pytest.approx(0.5, abs=1e-6)


def test_a_step_past_a_corner_between_samples_is_caught() -> None:
    """A long step whose two samples clear a pillar by more than the need while the segment passes nearer."""
    kinds, params, _ = pack_obstacles((Cylinder(center_en_m=(10.0, 10.0), radius_m=0.3, z_min_m=0.0, z_max_m=10.0),))
    # samples at x = 9.5 and 10.5 (0.56 m from the pillar's surface); the segment passes at 0.4 m < the need 0.46
    p, v = np.array([8.5, 10.7, 3.0]), np.array([2.5, 0.0, 0.0])
    timing = np.array([0.4, 0.8, 2.0, 0.0])  # 0.4 s steps, the candidate held for two of them
    margin = static_margins(p, v, v[None, :], _limits_array(), kinds, params, LOWER, UPPER, timing)[0]
    assert -0.5 < margin <= 0.4 - NEED + 1e-9


def test_a_step_closing_on_a_wall_counts_the_lag() -> None:
    kinds, params = _wall()
    p, v = np.array([5.0, 18.0, 3.0]), np.array([0.0, 2.0, 0.0])
    lim = _limits_array()
    plain = static_margins(p, v, v[None, :], lim, kinds, params, LOWER, UPPER, _timing(0.0))[0]
    lagged = static_margins(p, v, v[None, :], lim, kinds, params, LOWER, UPPER, _timing(0.1))[0]
    # the worst sample is near the stop, where the step closes slowly: the lag costs little there, but it costs
    assert plain - 0.1 * 2.0 < lagged < plain - 0.01
    along = np.array([2.0, 0.0, 0.0])
    q = np.array([5.0, 20.0 - R_SAFE, 3.0])
    args = (lim, kinds, params, LOWER, UPPER)
    assert static_margins(q, along, along[None, :], *args, _timing(0.1))[0] == pytest.approx(R_SAFE - NEED, abs=1e-6)


def _bend() -> tuple[npt.NDArray[np.int64], Vec, Vec]:
    """A path east along y = 5 that turns north on an arc of 1 m into a corridor at r_safe from a wall (x = 11)."""
    kinds, params, _ = pack_obstacles((Box(min_enu_m=(11.0, 0.0, 0.0), max_enu_m=(12.0, 20.0, 10.0)),))
    arc = [(9.5 + math.sin(a), 6.0 - math.cos(a), 3.0) for a in np.linspace(0.0, 0.5 * math.pi, 12)]
    return kinds, params, np.array([(2.0, 5.0, 3.0), *arc, (10.5, 15.0, 3.0)])


def test_following_a_bend_towards_a_wall_is_safe_by_the_path_rollout() -> None:
    """On the arc at 1.3 m/s: the straight stop runs into the wall the path turns away from, braking along the
    path does not; the shield keeps the wanted velocity only when it is given the path."""
    kinds, params, path = _bend()
    guide = make_guide(path, math.radians(90.0) * 0.85, 0.1)
    a = math.radians(60.0)
    p = np.array([9.5 + math.sin(a), 6.0 - math.cos(a), 3.0])
    v = 1.3 * np.array([math.cos(a), math.sin(a), 0.0])
    lim, timing = _limits_array(), _timing(0.1)
    s_m, _ = guide.project(p, 0.0, 0.5, 20.0)
    follow = np.array([s_m, 1.0, 0.5, 0.1, 0.15])
    straight = static_margins(p, v, v[None, :], lim, kinds, params, LOWER, UPPER, timing)[0]
    along = follow_margins(
        p, v, v[None, :], lim, kinds, params, LOWER, UPPER, timing, guide.points_enu_m, guide.tangents, guide.s_m,
        follow,
    )[0]  # fmt: skip
    assert straight < 0.0 <= along
    limits = ShieldLimits(
        max_speed_mps=2.5, max_accel_mps2=2.55, yaw_rate_rad_s=math.radians(90.0) * 0.85, pitch_slope=0.9,
        static_need_m=NEED, fence_side_m=0.1, fence_top_m=0.55, fence_floor_m=0.05, dt_s=0.1, hold_s=0.1,
        horizon_s=2.0, lag_s=0.1,
    )  # fmt: skip
    none = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    args = (*none, kinds, params, LOWER, UPPER, limits)
    without = shield(p, v, v, *args, check_static=True, check_dynamic=True, prefer_side=0)
    path_arg = (guide.points_enu_m, guide.tangents, guide.s_m, follow)
    with_path = shield(p, v, v, *args, check_static=True, check_dynamic=True, prefer_side=0, path=path_arg)
    assert without.index != 0
    assert with_path.index == 0


def test_path_following_checks_the_static_world_a_stop_before_r_safe() -> None:
    """Following the path (TRACK, near it, no track) skips the static rollouts only while a stop from the current
    speed stays beyond r_safe: drifting at 1.5 m/s towards a wall 0.55 m away (outside r_safe, inside a stop)
    the shield steps in; without ``calm_brake`` it would only once inside r_safe, too late to brake."""
    from dataclasses import replace

    from planners import load_scenario
    from planners.apf import ApfParams, ApfWorld, OwnState, Tracks, initial_state, step

    doc = {
        "format": "msf-scenario/1", "name": "wall", "bounds": {"min": [0, 0, 0], "max": [40, 20, 10]},
        "start": [2, 10, 3], "goal": [38, 10, 3], "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_amsl_m": 400.0},
        "vehicle": {}, "obstacles": [{"type": "box", "min": [0, 10.7, 0], "max": [40, 11.5, 10]}],
    }  # fmt: skip
    scenario = load_scenario(doc)
    world = ApfWorld.from_scenario(scenario)
    path = np.array([[2.0, 10.0, 3.0], [38.0, 10.0, 3.0]])
    p, v = np.array([10.0, 10.15, 3.0]), np.array([0.8, 1.5, 0.0])
    counts = []
    for calm_brake in (True, False):
        params = ApfParams(calm_brake=calm_brake)
        state = replace(initial_state(path, scenario.vehicle, params), t_s=0.0, v_cmd=v.copy(), s_m=8.0)
        result = step(state, OwnState(pos_enu_m=p, vel_enu_mps=v, t_s=0.05), Tracks.empty(), world, params, 0.05)
        counts.append(result.state.shield_interventions)
    assert counts == [1, 0]
