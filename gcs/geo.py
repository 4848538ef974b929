"""Geodesy of the mission frame: WGS-84 positions and every vehicle's own local NED frame.

Pure functions over numpy (pymap3d does the WGS-84 work; no hand-written ellipsoid maths).

The *mission frame* is NED about the site origin (``site:`` in the mission file). A GPS
vehicle's *local frame* is NED about its own EKF origin (where it booted, about). The map from
one NED frame to another is exactly affine (NED -> ECEF is a rotation plus a translation, and so
is its inverse), so ``VehicleFrame`` computes the rotation and offset once per origin and then
converts every pose with one matrix product: cheap at any rate, and exact for any distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Geodetic:
    """A WGS-84 position: latitude and longitude in degrees, altitude above mean sea level, m."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(x) for x in (self.lat_deg, self.lon_deg, self.alt_amsl_m)):
            raise ValueError(f"geodetic position must be finite, got {self}")
        if not -90.0 <= self.lat_deg <= 90.0 or not -180.0 <= self.lon_deg <= 180.0:
            raise ValueError(f"latitude/longitude out of range: {self}")


def geodetic_to_ned(point: Geodetic, origin: Geodetic) -> FloatArray:
    """``point`` as NED metres about ``origin`` (WGS-84)."""
    n, e, d = pymap3d.geodetic2ned(
        point.lat_deg,
        point.lon_deg,
        point.alt_amsl_m,
        origin.lat_deg,
        origin.lon_deg,
        origin.alt_amsl_m,
    )
    return np.array([float(n), float(e), float(d)])


def ned_to_geodetic(ned: FloatArray | tuple[float, float, float], origin: Geodetic) -> Geodetic:
    """Inverse of ``geodetic_to_ned``."""
    lat, lon, alt = pymap3d.ned2geodetic(
        float(ned[0]),
        float(ned[1]),
        float(ned[2]),
        origin.lat_deg,
        origin.lon_deg,
        origin.alt_amsl_m,
    )
    return Geodetic(float(lat), float(lon), float(alt))


def _ned_to_ecef_rotation(origin: Geodetic) -> FloatArray:
    """Columns: the N, E, D unit vectors of ``origin``'s NED frame in ECEF."""
    cols = []
    for n, e, d in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
        u, v, w = pymap3d.enu2uvw(e, n, -d, origin.lat_deg, origin.lon_deg)
        cols.append([float(u), float(v), float(w)])
    return np.array(cols).T


@dataclass(frozen=True)
class TangentFrame:
    """NED about a fixed ``origin`` whose ECEF position and axes are computed once: ``ned``
    is ``geodetic_to_ned(point, origin)`` (the same WGS-84 maths, by pymap3d, summed in another
    order: equal to micrometres) at half its cost, for an origin many points are placed about."""

    origin: Geodetic
    ecef: FloatArray
    axes: FloatArray
    """Columns: the N, E, D unit vectors in ECEF."""

    @classmethod
    def at(cls, origin: Geodetic) -> TangentFrame:
        x, y, z = pymap3d.geodetic2ecef(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m)
        return cls(origin, np.array([float(x), float(y), float(z)]), _ned_to_ecef_rotation(origin))

    def ned(self, point: Geodetic) -> FloatArray:
        """``point`` as NED metres about ``origin``."""
        x, y, z = pymap3d.geodetic2ecef(point.lat_deg, point.lon_deg, point.alt_amsl_m)
        return (np.array([float(x), float(y), float(z)]) - self.ecef) @ self.axes


@dataclass(frozen=True)
class VehicleFrame:
    """A vehicle's local NED frame (about ``origin``) placed in the mission frame (``site``).

    ``mission = rotation @ local + offset``; ``offset`` is the vehicle origin's mission-frame
    position. The identity frame (indoor missions, mocap) has ``origin = site = None``.
    """

    origin: Geodetic | None
    site: Geodetic | None
    rotation: FloatArray
    offset: FloatArray

    @classmethod
    def identity(cls) -> VehicleFrame:
        return cls(None, None, np.eye(3), np.zeros(3))

    @classmethod
    def between(cls, origin: Geodetic, site: Geodetic) -> VehicleFrame:
        """The frame of a vehicle whose EKF origin is ``origin``, in the mission frame at ``site``."""
        r_local = _ned_to_ecef_rotation(origin)
        r_site = _ned_to_ecef_rotation(site)
        return cls(origin, site, r_site.T @ r_local, geodetic_to_ned(origin, site))

    # The identity frame (``origin is None``) converts by copying: a pose a tick indoors would
    # otherwise pay two matrix products to be multiplied by one.

    def to_mission(self, local: FloatArray) -> FloatArray:
        """A local NED position (m) in the mission frame; works on ``(3,)`` and ``(N, 3)``."""
        if self.origin is None:
            return np.array(local, dtype=np.float64)
        p = np.asarray(local, dtype=np.float64)
        return p @ self.rotation.T + self.offset

    def to_local(self, mission: FloatArray) -> FloatArray:
        """A mission-frame position (m) in this vehicle's local NED frame."""
        if self.origin is None:
            return np.array(mission, dtype=np.float64)
        p = np.asarray(mission, dtype=np.float64)
        return (p - self.offset) @ self.rotation

    def velocity_to_mission(self, local: FloatArray) -> FloatArray:
        if self.origin is None:
            return np.array(local, dtype=np.float64)
        return np.asarray(local, dtype=np.float64) @ self.rotation.T

    def velocity_to_local(self, mission: FloatArray) -> FloatArray:
        if self.origin is None:
            return np.array(mission, dtype=np.float64)
        return np.asarray(mission, dtype=np.float64) @ self.rotation

    def origin_distance(self, other: Geodetic) -> float:
        """How far (m, 3-D) ``other`` lies from this frame's origin; 0 for the identity frame."""
        if self.origin is None:
            return 0.0
        return float(np.linalg.norm(geodetic_to_ned(other, self.origin)))
