"""Offboard position + velocity setpoints (type mask 2496, MAVSDK ``set_position_velocity_ned``): PX4's position
control with velocity feed-forward, ``v = v_ff + K (p_sp - p)``, then the model's limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.autopilot import Autopilot
from sim.flight import position_feedforward_velocity
from sim.modes import Mode

from .helpers import Gcs, run_checked, scenario

POS_VEL_MASK = 2496  # position, velocity and yaw used; acceleration and yaw rate ignored
POSITION_MASK = 2552


def _airborne() -> tuple[Autopilot, Gcs]:
    ap, gcs = Autopilot(scenario("paper-map3")), Gcs()
    ap.params.set("MIS_TAKEOFF_ALT", 3.0)
    ap.on_message(gcs.command(400, 1), ap.t_s)
    ap.on_message(gcs.command(22, *([math.nan] * 7)), ap.t_s)
    run_checked(ap, 15.0, stop=lambda a: a.mode == Mode.HOLD)
    assert ap.mode == Mode.HOLD and not ap.state.landed
    return ap, gcs


def _send(ap: Autopilot, gcs: Gcs, mask: int, pos: np.ndarray, vel: np.ndarray) -> None:
    ap.on_message(gcs.set_position_target_local_ned(0, 1, 1, 1, mask, *pos, *vel, 0, 0, 0, 0, 0), ap.t_s)


def _track_moving_target(mask: int, vel_ned: np.ndarray, seconds: float) -> tuple[Autopilot, float, np.ndarray]:
    """Stream a target moving at ``vel_ned`` from the hover point at 20 Hz; the final position error and velocity."""
    ap, gcs = _airborne()
    start, t0 = np.asarray(ap.state.pos_ned_m), ap.t_s
    _send(ap, gcs, mask, start, vel_ned)
    ap.on_message(gcs.command(176, 1, 6, 0), ap.t_s)
    assert ap.mode == Mode.OFFBOARD
    while ap.t_s - t0 < seconds:
        _send(ap, gcs, mask, start + vel_ned * (ap.t_s - t0), vel_ned)
        run_checked(ap, 0.05)
    target = start + vel_ned * (ap.t_s - t0)
    return ap, float(np.linalg.norm(np.asarray(ap.state.pos_ned_m) - target)), np.asarray(ap.state.vel_ned_mps)


def test_feedforward_tracks_a_moving_setpoint_without_lag() -> None:
    vel = np.array([1.2, 0.6, -0.4])  # climbing at 16 deg: inside the pitch limit
    ap, error, flown = _track_moving_target(POS_VEL_MASK, vel, 12.0)
    # the residual is the 20 Hz sample hold (|v| * 0.05 s / 2 on average), not a 1/K lag
    assert error < 0.06 and np.linalg.norm(flown - vel) < 0.03
    assert not [e for e in ap.events if e["event"] == "limit_clamp"]
    _, lag, _ = _track_moving_target(POSITION_MASK, vel, 12.0)
    assert lag > 0.5  # a position-only setpoint trails a moving target: the feed-forward is what closes the gap


@pytest.mark.parametrize("gain", [None, 0.5])
def test_position_error_decays_at_the_px4_gain(gain: float | None) -> None:
    ap, gcs = _airborne()
    if gain is not None:
        assert ap.params.set("MPC_XY_P", gain)
    hover = np.asarray(ap.state.pos_ned_m)
    target = hover + np.array([0.0, 0.4, 0.0])  # 0.4 m east, no feed-forward: v = K * error (below accel caps)
    _send(ap, gcs, POS_VEL_MASK, target, np.zeros(3))
    ap.on_message(gcs.command(176, 1, 6, 0), ap.t_s)
    errors = []
    for _ in range(60):
        _send(ap, gcs, POS_VEL_MASK, target, np.zeros(3))
        run_checked(ap, 0.05)
        errors.append(float(np.linalg.norm(target - np.asarray(ap.state.pos_ned_m))))
    rate = -np.diff(np.log(errors[20:50])) / 0.05  # once the velocity has caught up with K * error
    assert np.median(rate) == pytest.approx(0.95 if gain is None else gain, rel=0.05)


def test_feedforward_law_and_its_caps() -> None:
    pos, target = np.array([1.0, 2.0, -3.0]), np.array([2.0, 2.0, -5.0])
    v = position_feedforward_velocity(pos, target, np.array([0.5, -0.5, 0.0]), 5.0, (0.95, 1.0))
    np.testing.assert_allclose(v, [0.5 + 0.95, -0.5, -2.0])
    capped = position_feedforward_velocity(pos, pos, np.array([6.0, 8.0, 1.0]), 5.0, (0.95, 1.0))
    np.testing.assert_allclose(capped, [3.0, 4.0, 1.0])  # horizontal part capped at MPC_XY_VEL_MAX
