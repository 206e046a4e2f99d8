"""The simulator's clock: a stall is caught up by at most ``MAX_CATCH_UP_S`` of simulation time, then time slips."""

from __future__ import annotations

import time

import pytest

from sim.runner import MAX_CATCH_UP_S, Simulator, pace
from sim.transport import parse_url
from tests.sim.helpers import scenario


def test_on_schedule_waits_for_the_next_tick() -> None:
    delay, slip = pace(10.004, 10.0, speedup=1.0)
    assert delay == pytest.approx(0.004)
    assert slip == 0.0


def test_a_small_lag_is_caught_up_without_slipping() -> None:
    delay, slip = pace(10.0, 10.0 + 0.5 * MAX_CATCH_UP_S, speedup=1.0)
    assert (delay, slip) == (0.0, 0.0)


@pytest.mark.parametrize("speedup", [1.0, 10.0, 100.0])
def test_a_long_stall_slips_to_the_catch_up_bound_in_simulation_time(speedup: float) -> None:
    delay, slip = pace(10.0, 10.3, speedup=speedup)
    assert delay == 0.0
    behind_wall_s = 0.3 - slip
    assert behind_wall_s * speedup == pytest.approx(MAX_CATCH_UP_S)


class _Stalling(Simulator):
    """A simulator whose tick only advances the clock (no I/O), with one stall of ``stall_s`` wall seconds."""

    def __init__(self, stall_at_s: float, stall_s: float, **kwargs: object) -> None:
        super().__init__(scenario(), [parse_url("udpin:127.0.0.1:0")], **kwargs)  # type: ignore[arg-type]
        self.stall_at_s, self.stall_s = stall_at_s, stall_s
        self.ticks: list[tuple[float, float]] = []  # (wall after the tick, simulation time)

    def tick(self) -> None:
        ap = self.autopilot
        ap._ticks += 1  # the clock alone: a real tick would make the burst depend on its cost
        if self.stall_at_s <= ap.t_s < self.stall_at_s + ap.dt_s / 2:
            time.sleep(self.stall_s)
        self.ticks.append((time.monotonic(), ap.t_s))


def test_after_a_stall_the_simulator_does_not_run_seconds_of_flight_in_a_burst() -> None:
    # 0.3 s of wall stall at --speedup 10 is 3 s of flight; the old loop ran all of it back to back.
    sim = _Stalling(stall_at_s=0.5, stall_s=0.3, speedup=10.0)
    with sim:
        sim.run(duration_s=1.5)
    stall_end_wall, stall_sim = next((w, t) for w, t in sim.ticks if t >= 0.5 - 1e-9)
    window_s = 0.005  # wall seconds just after the stall
    burst = max(t for w, t in sim.ticks if w <= stall_end_wall + window_s) - stall_sim
    paced = window_s * sim.speedup  # what the schedule itself allows in that window
    assert burst <= MAX_CATCH_UP_S + paced + 2 * sim.autopilot.dt_s
