"""Traffic: ADSB_VEHICLE reports as moving obstacles (position and velocity, ENU about a home point).

Reference: https://mavlink.io/en/messages/common.html#ADSB_VEHICLE. A track expires ``expire_s`` after its last
report. ``heading`` is degrees clockwise from north (cdeg on the wire), ``hor_velocity`` cm/s, ``ver_velocity``
cm/s positive up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from vehicle_link.plan_file import Home
from vehicle_link.plan_mission import geodetic_to_enu

__all__ = ["Track", "Traffic"]

_FLAG_VALID_COORDS = 1
_FLAG_VALID_ALTITUDE = 2
_FLAG_VALID_HEADING = 4
_FLAG_VALID_VELOCITY = 8


@dataclass(frozen=True, kw_only=True)
class Track:
    icao_address: int
    callsign: str
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    heading_deg: float
    speed_h_mps: float
    speed_up_mps: float
    updated_s: float

    def vel_enu_mps(self) -> tuple[float, float, float]:
        heading = math.radians(self.heading_deg)
        return (self.speed_h_mps * math.sin(heading), self.speed_h_mps * math.cos(heading), self.speed_up_mps)

    def pos_enu_m(self, home: Home) -> tuple[float, float, float]:
        """Position in ENU metres about ``home`` (via pymap3d)."""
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

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        if msg.get_type() != "ADSB_VEHICLE" or not msg.flags & _FLAG_VALID_COORDS:
            return []
        callsign = msg.callsign.decode("ascii", "replace") if isinstance(msg.callsign, bytes) else str(msg.callsign)
        valid_velocity = bool(msg.flags & _FLAG_VALID_VELOCITY)
        self._tracks[int(msg.ICAO_address)] = Track(
            icao_address=int(msg.ICAO_address),
            callsign=callsign.rstrip("\x00 "),
            lat_deg=msg.lat / 1e7,
            lon_deg=msg.lon / 1e7,
            alt_amsl_m=msg.altitude / 1000.0 if msg.flags & _FLAG_VALID_ALTITUDE else math.nan,
            heading_deg=msg.heading / 100.0 if msg.flags & _FLAG_VALID_HEADING else 0.0,
            speed_h_mps=msg.hor_velocity / 100.0 if valid_velocity else 0.0,
            speed_up_mps=msg.ver_velocity / 100.0 if valid_velocity else 0.0,
            updated_s=now_s,
        )
        return []

    def tracks(self, now_s: float) -> list[Track]:
        """Live tracks (reported within ``expire_s``), dropping the expired ones."""
        for icao in [k for k, t in self._tracks.items() if now_s - t.updated_s > self.expire_s]:
            del self._tracks[icao]
        return sorted(self._tracks.values(), key=lambda t: t.icao_address)
