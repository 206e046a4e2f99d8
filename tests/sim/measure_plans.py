"""Measure the fence's hold distance and the orbit's radius error quoted in ``sim/README.md`` (not a test).

Run: ``.venv/bin/python -m tests.sim.measure_plans``. Simulation time, sans-I/O, every step checked against the
limits (paper-map1 limits, obstacles removed). Prints, per offboard speed, where GF_ACTION hold caught the breach
and where the vehicle holds; per orbit, the largest radius error from the first step on the circle and 5 s later.
"""

from __future__ import annotations

from sim.modes import Mode

from .helpers import airborne, command_ack, run_checked, stream_setpoints
from .test_orbit import _orbit_command
from .test_plans import FENCE, SC, SQUARE_ENU, _polygon, _upload


def hold_distances() -> None:
    for speed in (1.0, 2.0, 3.0):
        ap, gcs = airborne(SC)
        _upload(ap, gcs, _polygon(gcs, SQUARE_ENU), FENCE)  # the east side is x = 8 m
        stream_setpoints(ap, gcs, 0.2, 2503, vel=(0.0, speed, 0.0))
        command_ack(ap, gcs, 176, 1, 6, 0)
        stream_setpoints(ap, gcs, 8.0 / speed, 2503, vel=(0.0, speed, 0.0))
        breach = next(e for e in ap.events if e["event"] == "geofence_breach")
        run_checked(ap, 10.0)
        assert ap.mode == Mode.HOLD
        past_breach, past_hold = breach["pos_enu_m"][0] - 8.0, float(ap.pos_enu()[0]) - 8.0
        print(f"hold at {speed:.0f} m/s: breach logged {past_breach:.3f} m past the line, holds {past_hold:.2f} m past")


def orbit_errors() -> None:
    for radius, speed in ((1.0, 5.0), (3.0, 2.0), (3.0, 10.0), (7.0, 10.0)):
        ap, gcs = airborne(SC, altitude_m=4.0)
        _orbit_command(ap, gcs, radius, speed, 0.0, 6.0)
        assert ap.orbit is not None
        errors: list[tuple[float, float]] = []
        while ap.t_s < 60.0:
            run_checked(ap, ap.dt_s)
            if ap.orbit.circling:
                errors.append((ap.t_s, abs(ap.orbit.radius_error_m(ap.pos()))))
        start = errors[0][0]
        late = max(e for t, e in errors if t > start + 5.0)
        print(
            f"orbit r = {radius:g} m, asked {speed:g} m/s, flown {ap.orbit.orbit.speed_mps:.2f} m/s: "
            f"radius error <= {max(e for _, e in errors):.3f} m on the circle, <= {late:.4f} m after 5 s"
        )


def main() -> None:
    hold_distances()
    orbit_errors()
    limits = SC.limits
    print(f"(limits: {limits.max_yaw_rate_dps:g} deg/s, {limits.max_accel_mps2:g} m/s^2, {limits.max_speed_mps:g} m/s)")


if __name__ == "__main__":
    main()
