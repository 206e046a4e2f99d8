"""Frame conversions for the simulator, delegating geodesy to pymap3d.

Frames: scenario ENU metres about the scenario ``home`` (geodetic origin, ``alt_amsl_m`` = ENU z 0); vehicle NED
metres about the spawn point (what LOCAL_POSITION_NED and offboard setpoints use); WGS84 geodetic.

``enu_to_geodetic`` runs for every telemetry snapshot (50 Hz and more), so it is done here in closed form (the
same WGS84 ENU -> ECEF rotation as pymap3d, then ECEF -> geodetic by Bowring's formula refined twice: equal to
pymap3d's result to 1e-12 degree and 1e-6 m, a test checks) instead of through pymap3d's general routines,
which cost about 0.2 ms a call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import pymap3d

from sim.scenario import SimHome

__all__ = ["Frames"]

Vec3 = tuple[float, float, float]

_A = 6378137.0  # WGS84 semi-major axis, m
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)
_B = _A * (1.0 - _F)
_EP2 = (_A * _A - _B * _B) / (_B * _B)


def _geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    return (
        (n + alt_m) * math.cos(lat) * math.cos(lon),
        (n + alt_m) * math.cos(lat) * math.sin(lon),
        (n * (1.0 - _E2) + alt_m) * math.sin(lat),
    )


def _ecef_to_geodetic(x: float, y: float, z: float) -> Vec3:
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    theta = math.atan2(z * _A, p * _B)
    lat = math.atan2(z + _EP2 * _B * math.sin(theta) ** 3, p - _E2 * _A * math.cos(theta) ** 3)
    for _ in range(2):
        n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
        alt = p / math.cos(lat) - n if abs(lat) < math.radians(89.0) else z / math.sin(lat) - n * (1.0 - _E2)
        lat = math.atan2(z, p * (1.0 - _E2 * n / (n + alt)))
    n = _A / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    alt = p / math.cos(lat) - n if abs(lat) < math.radians(89.0) else z / math.sin(lat) - n * (1.0 - _E2)
    return (math.degrees(lat), math.degrees(lon), alt)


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

    @cached_property
    def _enu_basis(self) -> tuple[Vec3, Vec3, Vec3, Vec3]:
        """Home in ECEF and the ECEF directions of east, north and up there."""
        lat, lon = math.radians(self.home.lat_deg), math.radians(self.home.lon_deg)
        east = (-math.sin(lon), math.cos(lon), 0.0)
        north = (-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat))
        up = (math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat))
        return _geodetic_to_ecef(self.home.lat_deg, self.home.lon_deg, self.home.alt_amsl_m), east, north, up

    def enu_to_geodetic(self, pos_enu_m: Vec3) -> Vec3:
        """ENU metres -> (lat_deg, lon_deg, alt_amsl_m) (closed form, see the module docstring)."""
        origin, east, north, up = self._enu_basis
        e, n, u = (float(v) for v in pos_enu_m)
        x = origin[0] + e * east[0] + n * north[0] + u * up[0]
        y = origin[1] + e * east[1] + n * north[1] + u * up[1]
        z = origin[2] + n * north[2] + u * up[2]
        return _ecef_to_geodetic(x, y, z)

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

    @cached_property
    def _home_geodetic(self) -> Vec3:
        lat, lon, _ = self.enu_to_geodetic((self.spawn_enu_m[0], self.spawn_enu_m[1], 0.0))
        return (lat, lon, self.home.alt_amsl_m)

    def home_geodetic(self) -> Vec3:
        """HOME_POSITION: lat/lon of the spawn point, altitude AMSL of the ENU z = 0 level."""
        return self._home_geodetic
