"""World NED <-> geodetic conversion about the fleet's origin (WGS-84, through pymap3d).

The same geodesy a GCS uses, so that a simulated GLOBAL_POSITION_INT and a simulated
GPS_GLOBAL_ORIGIN are what a real vehicle at that place would send.
"""

from __future__ import annotations

import numpy as np
import pymap3d


def ned_to_geodetic(
    north: float, east: float, down: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_amsl_m) of a NED point relative to the origin."""
    # A hostile target (NaN, inf) converts to NaN, which the caller's checks refuse; quietly.
    with np.errstate(invalid="ignore", over="ignore"):
        lat, lon, alt = pymap3d.ned2geodetic(north, east, down, lat0, lon0, alt0)
    return float(lat), float(lon), float(alt)


def geodetic_to_ned(
    lat: float, lon: float, alt: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """Inverse of ``ned_to_geodetic``."""
    with np.errstate(invalid="ignore", over="ignore"):
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, lat0, lon0, alt0)
    return float(n), float(e), float(d)
