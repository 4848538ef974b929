"""Local NED <-> geodetic conversion about a fixed origin (flat earth; arenas are small)."""

from __future__ import annotations

import math

EARTH_RADIUS_M = 6_378_137.0


def ned_to_geodetic(
    north: float, east: float, down: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_amsl_m) of a NED point relative to the origin."""
    lat = lat0 + math.degrees(north / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return lat, lon, alt0 - down


def geodetic_to_ned(
    lat: float, lon: float, alt: float, lat0: float, lon0: float, alt0: float
) -> tuple[float, float, float]:
    """Inverse of ``ned_to_geodetic``."""
    north = math.radians(lat - lat0) * EARTH_RADIUS_M
    east = math.radians(lon - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return north, east, alt0 - alt
