"""Frame conversions for the simulator, delegating geodesy to pymap3d.

Frames: scenario ENU metres about the scenario ``home`` (geodetic origin, ``alt_amsl_m`` = ENU z 0); vehicle NED
metres about the spawn point (what LOCAL_POSITION_NED and offboard setpoints use); WGS84 geodetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d

from sim.scenario import SimHome

__all__ = ["Frames"]

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, kw_only=True)
class Frames:
    """Conversions between ENU (scenario), NED (about the spawn point) and geodetic coordinates."""

    home: SimHome
    spawn_enu_m: Vec3

    def ned_to_enu(self, pos_ned_m: Vec3) -> Vec3:
        n, e, d = pos_ned_m
        sx, sy, sz = self.spawn_enu_m
        return (sx + e, sy + n, sz - d)

    def enu_to_ned(self, pos_enu_m: Vec3) -> Vec3:
        x, y, z = pos_enu_m
        sx, sy, sz = self.spawn_enu_m
        return (y - sy, x - sx, sz - z)

    def enu_to_geodetic(self, pos_enu_m: Vec3) -> Vec3:
        """ENU metres -> (lat_deg, lon_deg, alt_amsl_m)."""
        lat, lon, alt = pymap3d.enu2geodetic(
            pos_enu_m[0], pos_enu_m[1], pos_enu_m[2], self.home.lat_deg, self.home.lon_deg, self.home.alt_amsl_m
        )
        return (float(lat), float(lon), float(alt))

    def geodetic_to_enu(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> Vec3:
        """(lat_deg, lon_deg, alt_amsl_m) -> ENU metres."""
        x, y, z = pymap3d.geodetic2enu(
            lat_deg, lon_deg, alt_amsl_m, self.home.lat_deg, self.home.lon_deg, self.home.alt_amsl_m
        )
        return (float(x), float(y), float(z))

    def relative_item_to_enu(self, lat_deg: float, lon_deg: float, alt_rel_m: float) -> Vec3:
        """A mission item in a relative-altitude frame: its altitude is ENU z exactly (home AMSL = ENU z 0)."""
        x, y, _ = self.geodetic_to_enu(lat_deg, lon_deg, self.home.alt_amsl_m)
        return (x, y, alt_rel_m)

    def home_geodetic(self) -> Vec3:
        """HOME_POSITION: lat/lon of the spawn point, altitude AMSL of the ENU z = 0 level."""
        lat, lon, _ = self.enu_to_geodetic((self.spawn_enu_m[0], self.spawn_enu_m[1], 0.0))
        return (lat, lon, self.home.alt_amsl_m)
