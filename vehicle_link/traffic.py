"""Traffic: ADSB_VEHICLE reports as moving obstacles (position and velocity, ENU about a home point).

Reference: https://mavlink.io/en/messages/common.html#ADSB_VEHICLE. A report describes the emitter ``tslc`` seconds
before it arrived (time since last communication): the track is **back-dated** by it, as ArduPilot's AP_ADSB does
(``updated_s = arrival - tslc``), so prediction to a later time covers the whole age. ``heading`` is the course
over ground, degrees clockwise from north (cdeg on the wire), ``hor_velocity`` cm/s (valid with flag 8,
VALID_VELOCITY), ``ver_velocity`` cm/s positive up (valid only with flag 128, VERTICAL_VELOCITY_VALID; otherwise
the climb rate counts as 0). A track expires ``expire_s`` after its last report.

ADS-B carries no size: :class:`RadiusRegistry` maps callsigns to radii (side information, e.g. from a plan's
scenario), with a conservative default for every unknown emitter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from vehicle_link.plan_file import Home
from vehicle_link.plan_mission import geodetic_to_enu

__all__ = ["RadiusRegistry", "Track", "Traffic"]

_FLAG_VALID_COORDS = 1
_FLAG_VALID_ALTITUDE = 2
_FLAG_VALID_HEADING = 4
_FLAG_VALID_VELOCITY = 8
_FLAG_VERTICAL_VELOCITY_VALID = 128


@dataclass(frozen=True, kw_only=True)
class Track:
    """One emitter's last report; ``updated_s`` is the time the report describes (arrival minus ``tslc_s``)."""

    icao_address: int
    callsign: str
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_deg: float
    speed_h_mps: float
    speed_up_mps: float
    updated_s: float
    tslc_s: int = 0
    received_s: float = math.nan

    def vel_enu_mps(self) -> tuple[float, float, float]:
        heading = math.radians(self.heading_deg)
        return (self.speed_h_mps * math.sin(heading), self.speed_h_mps * math.cos(heading), self.speed_up_mps)

    def pos_enu_m(self, home: Home) -> tuple[float, float, float]:
        """Position in ENU metres about ``home`` (via pymap3d), as of ``updated_s``."""
        return geodetic_to_enu(self.lat_deg, self.lon_deg, self.alt_amsl_m, home)

    def predicted_enu_m(self, home: Home, now_s: float) -> tuple[float, float, float]:
        """Position extrapolated at constant velocity to ``now_s`` (same clock as ``updated_s``)."""
        dt = max(0.0, now_s - self.updated_s)
        pos, vel = self.pos_enu_m(home), self.vel_enu_mps()
        return (pos[0] + vel[0] * dt, pos[1] + vel[1] * dt, pos[2] + vel[2] * dt)


@dataclass
class Traffic:
    """ADS-B tracks by ICAO address."""

    expire_s: float = 10.0
    _tracks: dict[int, Track] = field(default_factory=dict)
    reports: int = 0

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if msg.get_type() != "ADSB_VEHICLE" or not msg.flags & _FLAG_VALID_COORDS:
            return []
        callsign = msg.callsign.decode("ascii", "replace") if isinstance(msg.callsign, bytes) else str(msg.callsign)
        flags = int(msg.flags)
        tslc = int(msg.tslc)
        self.reports += 1
        self._tracks[int(msg.ICAO_address)] = Track(
            icao_address=int(msg.ICAO_address),
            callsign=callsign.rstrip("\x00 "),
            lat_deg=msg.lat / 1e7,
            lon_deg=msg.lon / 1e7,
            alt_amsl_m=msg.altitude / 1000.0 if flags & _FLAG_VALID_ALTITUDE else math.nan,
            heading_deg=msg.heading / 100.0 if flags & _FLAG_VALID_HEADING else 0.0,
            speed_h_mps=msg.hor_velocity / 100.0 if flags & _FLAG_VALID_VELOCITY else 0.0,
            speed_up_mps=msg.ver_velocity / 100.0 if flags & _FLAG_VERTICAL_VELOCITY_VALID else 0.0,
            updated_s=now_s - tslc,
            tslc_s=tslc,
            received_s=now_s,
        )
        return []

    def latest(self, icao_address: int) -> Track | None:
        """The last report of one emitter (``None`` if none is kept)."""
        return self._tracks.get(icao_address)

    def tracks(self, now_s: float) -> list[Track]:
        """Live tracks (described within ``expire_s``), dropping the expired ones."""
        for icao in [k for k, t in self._tracks.items() if now_s - t.updated_s > self.expire_s]:
            del self._tracks[icao]
        return sorted(self._tracks.values(), key=lambda t: t.icao_address)


@dataclass(frozen=True)
class RadiusRegistry:
    """Radius (m) of each known emitter by callsign; ``default_m`` for any other (conservative: 1.0 m)."""

    radii_m: Mapping[str, float] = field(default_factory=dict)
    default_m: float = 1.0

    def __post_init__(self) -> None:
        for name, radius in {**self.radii_m, "default_m": self.default_m}.items():
            if not (math.isfinite(radius) and radius > 0.0):
                raise ValueError(f"radius of {name!r}: must be a finite number > 0, got {radius!r}")

    def radius_m(self, callsign: str) -> float:
        return float(self.radii_m.get(callsign, self.default_m))
