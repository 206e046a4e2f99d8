"""Observations of the autopilot: the telemetry snapshot, the ADS-B view of moving obstacles, the log record."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from sim.modes import Mode
from sim.telemetry import AdsbTrack, OrbitStatus, Snapshot

if TYPE_CHECKING:
    from sim.autopilot import Autopilot

__all__ = ["adsb_tracks", "log_record", "orbit_status", "snapshot"]

FloatArray = npt.NDArray[np.float64]


def snapshot(ap: Autopilot, *, adsb: bool = True) -> Snapshot:
    """What the telemetry builders need, now (the ADS-B reports only if ``adsb``: they are due less often)."""
    enu = ap.pos_enu()
    lat, lon, _ = ap.frames.enu_to_geodetic((float(enu[0]), float(enu[1]), float(enu[2])))
    home_lat, home_lon, home_alt = ap.frames.home_geodetic()
    seq, total, mission_state = ap.mission_current()
    # body tilt from the acceleration of the point mass, capped at max_pitch (which doubles as the tilt limit)
    cap = math.tan(math.radians(ap.scenario.limits.max_pitch_deg))
    tilt = np.clip(ap.accel / 9.81, -min(cap, 1.0), min(cap, 1.0))
    cos_y, sin_y = math.cos(ap.state.yaw_rad), math.sin(ap.state.yaw_rad)
    forward, right = tilt[0] * cos_y + tilt[1] * sin_y, -tilt[0] * sin_y + tilt[1] * cos_y
    return Snapshot(
        t_s=ap.t_s,
        pos_ned_m=ap.state.pos_ned_m,
        vel_ned_mps=ap.state.vel_ned_mps,
        yaw_rad=ap.state.yaw_rad,
        yaw_rate_rad_s=ap.state.yaw_rate_rad_s,
        roll_rad=math.atan(right),
        pitch_rad=-math.atan(forward),
        lat_deg=lat,
        lon_deg=lon,
        alt_amsl_m=ap.scenario.home.alt_amsl_m + float(enu[2]),
        alt_rel_m=float(enu[2]),
        home_lat_deg=home_lat,
        home_lon_deg=home_lon,
        home_alt_amsl_m=home_alt,
        armed=ap.state.armed,
        mode=ap.mode,
        landed_state=ap.landed_state(),
        battery_frac=ap.state.battery_frac,
        fence_ok=ap.fence_ok and ap.plan_fence_ok,
        mission_seq=seq,
        mission_total=total,
        mission_state=mission_state,
        target=ap.setpoint_msg,
        pitch_slope=ap.vparams.pitch_slope,
        adsb=adsb_tracks(ap) if adsb else (),
        orbit=orbit_status(ap),
        terminated=ap.terminated,
    )


def orbit_status(ap: Autopilot) -> OrbitStatus | None:
    """The orbit being flown, for ORBIT_EXECUTION_STATUS (``None`` outside ORBIT)."""
    if ap.mode != Mode.ORBIT or ap.orbit is None:
        return None
    orbit = ap.orbit.orbit
    enu = ap.frames.ned_to_enu((orbit.center_ne_m[0], orbit.center_ne_m[1], orbit.down_m))
    lat, lon, _ = ap.frames.enu_to_geodetic((enu[0], enu[1], 0.0))
    return OrbitStatus(
        radius_m=orbit.signed_radius_m, lat_deg=lat, lon_deg=lon, alt_amsl_m=ap.scenario.home.alt_amsl_m + enu[2]
    )


def _report_noise(seed: int, index: int, t_s: float) -> tuple[float, FloatArray]:
    """The dropout draw and six standard normal draws of obstacle ``index``'s report sent at ``t_s``: a pure
    function of (traffic seed, obstacle, send time in ms), so reports do not depend on what else was sent."""
    rng = np.random.default_rng([seed, index, round(t_s * 1000.0)])
    return float(rng.random()), rng.standard_normal(6)


def adsb_tracks(ap: Autopilot) -> tuple[AdsbTrack, ...]:
    """The moving obstacles as ADS-B reports sent now, per the scenario's ``traffic`` block.

    A report describes the obstacle ``latency_s`` ago (none is sent before ``latency_s``), plus Gaussian noise of
    ``pos_sigma_m`` (each ENU axis) and ``vel_sigma_mps`` (each axis); it is dropped with probability
    ``dropout``; ``tslc`` is the latency in whole seconds.
    """
    traffic = ap.scenario.traffic
    seen_s = ap.t_s - traffic.latency_s
    if seen_s < -1e-9:
        return ()
    tracks = []
    for index, track in enumerate(ap.world.tracks):
        draw, noise = _report_noise(traffic.seed, index, ap.t_s)
        if draw < traffic.dropout:
            continue
        p, v = track.state(max(seen_s, 0.0))
        p = p + traffic.pos_sigma_m * noise[:3]
        v = v + traffic.vel_sigma_mps * noise[3:]
        lat, lon, _ = ap.frames.enu_to_geodetic((float(p[0]), float(p[1]), float(p[2])))
        tracks.append(
            AdsbTrack(
                callsign=track.spec.id,
                lat_deg=lat,
                lon_deg=lon,
                alt_amsl_m=ap.scenario.home.alt_amsl_m + float(p[2]),
                heading_rad=math.atan2(float(v[0]), float(v[1])),
                speed_mps=float(np.hypot(v[0], v[1])),
                climb_mps=float(v[2]),
                tslc_s=math.floor(traffic.latency_s),
                climb_valid=True,
            )
        )
    return tuple(tracks)


def log_record(ap: Autopilot) -> dict[str, Any]:
    """One flight-log state record (ENU, SI units): distances to the nearest static obstacle (``None`` when there
    is none) and to each moving obstacle, and each moving obstacle's true centre (``dynamic_enu_m``)."""
    enu = ap.pos_enu()
    n, e, d = ap.state.vel_ned_mps
    dynamic = ap.world.dynamic_distances_m(enu, ap.t_s)
    nearest = ap.world.nearest_static_m(enu)
    return {
        "t": round(ap.t_s, 3),
        "pos_enu_m": [round(float(v), 4) for v in enu],
        "vel_enu_mps": [round(e, 4), round(n, 4), round(-d, 4)],
        "yaw_deg": round(math.degrees(ap.state.yaw_rad), 3),
        "mode": ap.mode.name,
        "armed": ap.state.armed,
        "landed_state": ap.landed_state().name,
        "nearest_static_m": None if math.isinf(nearest) else round(nearest, 4),
        "dynamic_m": {key: round(value, 4) for key, value in dynamic.items()},
        "dynamic_enu_m": {
            key: [round(float(v), 4) for v in pos] for key, pos in ap.world.dynamic_positions_enu_m(ap.t_s).items()
        },
    }
