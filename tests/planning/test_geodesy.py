from __future__ import annotations

import numpy as np
import pymap3d.vincenty
import pytest

from planning.geodesy import LocalFrame

HOME = LocalFrame(67.28, 14.4, 10.0)  # Bodø: far north, where flat-earth shortcuts hurt most


@pytest.mark.parametrize("azimuth_deg", [0, 45, 90, 135, 200, 290])
def test_round_trip_under_a_centimetre_at_50_km(azimuth_deg):
    a = np.radians(azimuth_deg)
    n, e = 50_000 * np.cos(a), 50_000 * np.sin(a)
    lat, lon = HOME.point_to_geodetic(n, e)
    bn, be = HOME.point_to_local(lat, lon)
    assert np.hypot(bn - n, be - e) < 0.01


def test_local_metres_agree_with_the_geodesic_near_home():
    # 1 km at 10 m AMSL: geodesic on the ellipsoid is shorter by 10/R (1.6 mm); tangent-plane error ~0.
    lat, lon = HOME.point_to_geodetic(600.0, 800.0)
    dist, az = pymap3d.vincenty.vdist(HOME.lat_deg, HOME.lon_deg, lat, lon)
    assert abs(float(dist) - 1000.0) < 0.003
    assert abs(float(az) - np.degrees(np.arctan2(800.0, 600.0))) < 1e-5


def test_home_is_the_origin_and_arrays_convert_elementwise():
    assert HOME.point_to_local(67.28, 14.4) == pytest.approx((0.0, 0.0), abs=1e-9)
    n = np.array([0.0, 1000.0, -20_000.0])
    e = np.array([0.0, -3000.0, 7_000.0])
    lat, lon = HOME.to_geodetic(n, e)
    assert lat.shape == (3,) and lat[1] > HOME.lat_deg > lat[2] and lon[1] < HOME.lon_deg < lon[2]
    bn, be = HOME.to_local(lat, lon)
    assert np.max(np.hypot(bn - n, be - e)) < 1e-6


def test_a_home_that_is_not_a_position_is_refused():
    with pytest.raises(ValueError, match="latitude"):
        LocalFrame(95.0, 0.0)
