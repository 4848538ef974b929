"""The simulator's one-point NED -> geodetic conversion agrees with pymap3d, everywhere on Earth."""

from __future__ import annotations

import math

import numpy as np
import pymap3d
from hypothesis import example, given
from hypothesis import strategies as st

from sitl.geo import geodetic_to_ned, ned_to_geodetic

lats = st.floats(-89.9, 89.9)
lons = st.floats(-180.0, 180.0)
alts = st.floats(-400.0, 9000.0)
offsets = st.floats(-20_000.0, 20_000.0)


def _lon_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@given(offsets, offsets, st.floats(-9000.0, 400.0), lats, lons, alts)
@example(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # on the equator and the prime meridian
@example(0.0, 5.0, -1.0, 0.0, 180.0, 0.0)  # across the antimeridian
@example(10.0, 0.0, -2.0, 89.9, 0.0, 0.0)  # near the pole, within You's formula
@example(0.0, 0.0, 0.0, 90.0, 0.0, 0.0)  # on the axis: pymap3d itself
@example(0.0, 0.0, 7_000_000.0, 0.0, 0.0, 0.0)  # the Earth's centre: pymap3d itself
def test_it_is_pymap3d_to_a_millimetre(
    n: float, e: float, d: float, lat0: float, lon0: float, alt0: float
) -> None:
    lat, lon, alt = ned_to_geodetic(n, e, d, lat0, lon0, alt0)
    rlat, rlon, ralt = (float(v) for v in pymap3d.ned2geodetic(n, e, d, lat0, lon0, alt0))
    # 1e-8 degrees is about a millimetre on the ground.
    assert abs(lat - rlat) < 1e-8
    if abs(rlat) < 89.99:  # at the pole every longitude is the same place
        assert _lon_diff_deg(lon, rlon) < 1e-8
    assert abs(alt - ralt) < 1e-3


@given(st.floats(-500.0, 500.0), st.floats(-500.0, 500.0), st.floats(-120.0, 5.0), lats, lons)
def test_a_point_comes_back_where_it_was(
    n: float, e: float, d: float, lat0: float, lon0: float
) -> None:
    got = geodetic_to_ned(*ned_to_geodetic(n, e, d, lat0, lon0, 488.0), lat0, lon0, 488.0)
    assert np.allclose(got, (n, e, d), atol=1e-6)


@given(st.sampled_from([math.nan, math.inf, -math.inf]), st.integers(0, 2))
def test_a_hostile_coordinate_gives_no_finite_position(bad: float, which: int) -> None:
    ned = [3.0, -2.0, -1.0]
    ned[which] = bad
    out = ned_to_geodetic(ned[0], ned[1], ned[2], 47.4, 8.5, 488.0)
    assert not all(math.isfinite(v) for v in out)
