"""Local north/east metres around home <-> WGS84: the one place latitude and longitude meet metres.

The local frame is the NED tangent plane at home (pymap3d's ned2geodetic/geodetic2ned on the WGS84
ellipsoid). A local (north, east) names the point at home's altitude whose NED projection is
(north, east); the inverse projection is solved by a short fixed-point iteration, so
to_local(to_geodetic(n, e)) returns (n, e) to well under a millimetre at 50 km.

Tangent-plane distances from home are shorter than ground distances by about R*theta^3/6:
3 cm at 20 km, 0.5 m at 50 km. Planning areas are far smaller than that matters for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike

_ITERATIONS = 4  # each halves the error by ~(r/R)^2; 4 reach 1e-9 m at 100 km


@dataclass(frozen=True)
class LocalFrame:
    """A NED tangent plane at home (lat_deg, lon_deg, alt_m AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"home ({self.lat_deg}, {self.lon_deg}) is not a latitude/longitude")

    def to_local(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Degrees -> (north_m, east_m) of the point at home altitude."""
        n, e, _ = pymap3d.geodetic2ned(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                       self.alt_m, self.lat_deg, self.lon_deg, self.alt_m)
        return np.asarray(n, float), np.asarray(e, float)

    def to_geodetic(self, north_m: ArrayLike, east_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(north_m, east_m) -> (lat_deg, lon_deg), exact inverse of to_local."""
        n = np.asarray(north_m, float)
        e = np.asarray(east_m, float)
        # The ground lies below the tangent plane by about r^2 / 2R; start there.
        down = (n**2 + e**2) / (2 * 6_371_000.0)
        qn, qe = n, e
        lat = lon = None
        for _ in range(_ITERATIONS):
            lat, lon, _ = pymap3d.ned2geodetic(qn, qe, down, self.lat_deg, self.lon_deg, self.alt_m)
            bn, be = self.to_local(lat, lon)
            qn, qe = qn + (n - bn), qe + (e - be)
        return np.asarray(lat, float), np.asarray(lon, float)

    def point_to_geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        lat, lon = self.to_geodetic(north_m, east_m)
        return float(lat), float(lon)

    def point_to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        n, e = self.to_local(lat_deg, lon_deg)
        return float(n), float(e)


def deg_to_e7(deg: float) -> int:
    """Degrees as MAVLink's int32 degE7 (MISSION_ITEM_INT x/y, GLOBAL_POSITION_INT lat/lon)."""
    return round(float(deg) * 1e7)
