"""World NED <-> geodetic conversion about the fleet's origin (WGS-84).

The same geodesy a GCS uses, so that a simulated GLOBAL_POSITION_INT and a simulated
GPS_GLOBAL_ORIGIN are what a real vehicle at that place would send.

``ned_to_geodetic`` runs for every GLOBAL_POSITION_INT of every vehicle, and pymap3d's
``ned2geodetic`` (numpy arrays, masks and ``isclose`` for one point) took about 60 % of the
simulator's CPU at 100 vehicles (``bench/bench_sitl.py``'s lock-step figure). So it is written
out here for one point with ``math``: the same steps as pymap3d (``enu2uvw``, then You (2000),
"Transformation of Cartesian to Geodetic Coordinates without Iterations", as in pymap3d's
``ecef2geodetic``), with pymap3d's ellipsoid and its ``geodetic2ecef`` for the origin.
``tests/test_sitl_geo.py`` holds it to pymap3d. Points within a metre of the Earth's axis (the
poles), where You's formula divides by zero, go to pymap3d itself.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pymap3d

_WGS84 = pymap3d.Ellipsoid.from_name("wgs84")
_A = float(_WGS84.semimajor_axis)
_B = float(_WGS84.semiminor_axis)
_E2 = _A * _A - _B * _B
_E = math.sqrt(_E2)


@lru_cache(maxsize=64)
def _origin(lat0: float, lon0: float, alt0: float) -> tuple[float, ...]:
    """ECEF of the origin and the sines and cosines of its latitude and longitude."""
    x0, y0, z0 = pymap3d.geodetic2ecef(lat0, lon0, alt0)
    la, lo = math.radians(lat0), math.radians(lon0)
    return float(x0), float(y0), float(z0), math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)


def _pymap3d_ned_to_geodetic(
    north: float, east: float, down: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    # A hostile target (NaN, inf) converts to NaN, which the caller's checks refuse; quietly.
    with np.errstate(invalid="ignore", over="ignore"):
        lat, lon, alt = pymap3d.ned2geodetic(north, east, down, lat0, lon0, alt0)
    return float(lat), float(lon), float(alt)


def ned_to_geodetic(
    north: float, east: float, down: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_amsl_m) of a NED point relative to the origin."""
    if not (
        math.isfinite(north)
        and math.isfinite(east)
        and math.isfinite(down)
        and math.isfinite(lat0)
        and math.isfinite(lon0)
        and math.isfinite(alt0)
    ):
        return _pymap3d_ned_to_geodetic(north, east, down, lat0, lon0, alt0)
    x0, y0, z0, sla, cla, slo, clo = _origin(lat0, lon0, alt0)
    up = -down
    # enu2uvw: the local offset turned into ECEF axes.
    t = cla * up - sla * north
    x = x0 + clo * t - slo * east
    y = y0 + slo * t + clo * east
    z = z0 + sla * up + cla * north
    # ecef2geodetic, You (2000) eqs 4a, 4b, 13, 4c, 7.
    q = x * x + y * y + z * z - _E2
    u = math.sqrt(0.5 * q + 0.5 * math.hypot(q, 2.0 * _E * z))
    hxy = math.hypot(x, y)
    if u < 1.0 or hxy < 1.0:
        return _pymap3d_ned_to_geodetic(north, east, down, lat0, lon0, alt0)
    hue = math.hypot(u, _E)
    beta = math.atan(hue / u * z / hxy)
    beta += ((_B * u - _A * hue + _E2) * math.sin(beta)) / (
        _A * hue / math.cos(beta) - _E2 * math.cos(beta)
    )
    lat = math.atan(_A / _B * math.tan(beta))
    lon = math.atan2(y, x)
    alt = math.hypot(z - _B * math.sin(beta), hxy - _A * math.cos(beta))
    if (x * x + y * y) / (_A * _A) + z * z / (_B * _B) < 1.0:
        alt = -alt  # inside the ellipsoid
    return math.degrees(lat), math.degrees(lon), alt


def geodetic_to_ned(
    lat: float, lon: float, alt: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """Inverse of ``ned_to_geodetic``."""
    with np.errstate(invalid="ignore", over="ignore"):
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, lat0, lon0, alt0)
    return float(n), float(e), float(d)
