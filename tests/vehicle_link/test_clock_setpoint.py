"""The control clock (vehicle time from ``time_boot_ms``) and the position + velocity setpoint (type mask 2496)."""

from __future__ import annotations

import math

import pytest

from tests.vehicle_link.scripted import PEER, wire
from vehicle_link.clock import ControlClock
from vehicle_link.mavlink import dialect
from vehicle_link.offboard import OffboardStreamer, PositionVelocityTargetNed


def test_clock_follows_a_vehicle_running_ten_times_faster() -> None:
    clock = ControlClock()
    for k in range(200):  # LOCAL_POSITION_NED at 50 Hz vehicle time = 500 Hz local
        local = 100.0 + k * 0.002
        clock.on_message(dialect.MAVLink_local_position_ned_message(round(k * 20 + 5000), *(0.0,) * 6), local)
    assert clock.rate == pytest.approx(10.0, rel=1e-6)
    last_local = 100.0 + 199 * 0.002
    assert clock.now(last_local + 0.1) == pytest.approx(5.0 + 199 * 0.02 + 1.0, abs=1e-6)
    assert clock.local_at(clock.now(last_local + 0.1) + 0.5, last_local + 0.1) == pytest.approx(last_local + 0.15)


def test_clock_is_monotonic_and_ignores_late_samples() -> None:
    clock = ControlClock()
    clock.observe(10.0, 0.0)
    clock.observe(11.0, 1.0)
    first = clock.now(1.5)
    clock.observe(10.9, 1.6)  # a delayed, older sample arrives late
    assert clock.now(1.6) >= first
    assert clock.last_boot_s == 11.0


def test_clock_restarts_when_the_vehicle_reboots() -> None:
    clock = ControlClock()
    clock.observe(500.0, 0.0)
    clock.observe(501.0, 1.0)
    clock.observe(0.5, 2.0)
    assert clock.now(2.0) == pytest.approx(0.5)


def test_clock_before_any_sample_is_the_local_clock() -> None:
    clock = ControlClock()
    assert not clock.synced and clock.now(42.0) == 42.0 and math.isnan(clock.last_boot_s)


def test_position_velocity_setpoint_uses_mask_2496() -> None:
    streamer = OffboardStreamer(peer=PEER, rate_hz=20.0)
    target = PositionVelocityTargetNed(north_m=1.0, east_m=2.0, down_m=-3.0, north_mps=0.5, east_mps=-0.5, down_mps=0.1)
    streamer.set_setpoint(target, 0.0)
    (msg,) = streamer.start(0.0)
    sent = wire(msg)
    assert sent.type_mask == 2496 and sent.coordinate_frame == 1
    assert (sent.x, sent.y, sent.z) == pytest.approx((1.0, 2.0, -3.0))
    assert (sent.vx, sent.vy, sent.vz) == pytest.approx((0.5, -0.5, 0.1))
    with pytest.raises(ValueError, match="PositionVelocityTargetNed"):
        PositionVelocityTargetNed(north_m=math.nan, east_m=0.0, down_m=0.0, north_mps=0.0, east_mps=0.0, down_mps=0.0)


def test_streamer_catches_up_after_late_wake_ups_but_not_after_a_stall() -> None:
    """A loop woken late (a loaded machine, a simulator at --speedup 10: 5 ms of wall time per period) keeps the
    rate: the next due time is already past, so the next tick sends again; after a stall the grid restarts."""
    target = PositionVelocityTargetNed(north_m=0.0, east_m=0.0, down_m=-3.0, north_mps=0.0, east_mps=0.0, down_mps=0.0)

    def sends(streamer: OffboardStreamer, wakes: list[float]) -> list[float]:
        streamer.set_setpoint(target, 0.0)
        streamer.start(0.0)
        out = []
        for now in wakes:
            while streamer.on_tick(now):  # the loop ticks again at once while a setpoint is due
                out.append(now)
        return out

    late = [0.05 * k + 0.07 for k in range(0, 200, 2)]  # every other period, 0.07 s late: 1.4 periods
    caught = sends(OffboardStreamer(peer=PEER, rate_hz=20.0, send_on_change=False, catch_up_periods=3.0), late)
    assert len(caught) == pytest.approx(200, abs=2)  # 20 Hz over the 10 s
    dropped = sends(OffboardStreamer(peer=PEER, rate_hz=20.0, send_on_change=False), late)
    assert len(dropped) < 0.7 * len(caught)  # without catching up (the old behaviour) the grid slips
    stalled = OffboardStreamer(peer=PEER, rate_hz=20.0, send_on_change=False, catch_up_periods=3.0)
    assert len(sends(stalled, [0.05, 1.0])) == 2  # 0.95 s late (19 periods): one send, no burst
    assert stalled.next_due_s == pytest.approx(1.05)
    with pytest.raises(ValueError, match="catch_up_periods"):
        OffboardStreamer(peer=PEER, catch_up_periods=-1.0)
