"""The simulator's closed-form ENU -> geodetic conversion agrees with pymap3d."""

from __future__ import annotations

import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.frames import Frames
from sim.scenario import SimHome


@settings(max_examples=200, deadline=None)
@given(
    lat=st.floats(-85.0, 85.0),
    lon=st.floats(-180.0, 180.0),
    alt=st.floats(-400.0, 5000.0),
    enu=st.tuples(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(-100, 3000)),
)
def test_enu_to_geodetic_matches_pymap3d(lat: float, lon: float, alt: float, enu: tuple[float, float, float]) -> None:
    frames = Frames(home=SimHome(lat_deg=lat, lon_deg=lon, alt_amsl_m=alt), spawn_enu_m=(0.0, 0.0, 0.0))
    got = frames.enu_to_geodetic(enu)
    want = pymap3d.enu2geodetic(*enu, lat, lon, alt)
    assert got[0] == pytest.approx(float(want[0]), abs=1e-11)
    assert (got[1] - float(want[1]) + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-11)
    assert got[2] == pytest.approx(float(want[2]), abs=1e-6)
