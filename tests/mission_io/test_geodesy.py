import math

import numpy as np
import pymap3d
import pymap3d.vincenty
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission_io.errors import MissionInputError
from mission_io.geodesy import GeoFrame, parse_origin


@settings(max_examples=60, deadline=None)
@given(lat=st.floats(-80, 80), lon=st.floats(-179, 179), alt=st.floats(-100, 3000),
       bearing=st.floats(0, 360), x=st.floats(-5000, 5000), y=st.floats(-5000, 5000))
def test_round_trip_under_a_centimetre_across_5_km(lat, lon, alt, bearing, x, y):
    frame = GeoFrame(lat, lon, alt, bearing)
    la, lo, _ = frame.to_wgs84(x, y)
    xx, yy = frame.from_wgs84(la, lo)
    assert math.hypot(xx - x, yy - y) < 0.01


def test_arrays_round_trip_and_keep_shape():
    frame = GeoFrame(47.397742, 8.545594, 488.0, bearing_deg=30.0)
    rng = np.random.default_rng(7)
    x, y = rng.uniform(-5000, 5000, 500), rng.uniform(-5000, 5000, 500)
    lat, lon, alt = frame.to_wgs84(x, y)
    assert lat.shape == (500,) and lon.shape == (500,)
    xx, yy = frame.from_wgs84(lat, lon)
    assert np.max(np.hypot(xx - x, yy - y)) < 0.01
    xx, yy = frame.from_wgs84(lat, lon, alt)
    assert np.max(np.hypot(xx - x, yy - y)) < 0.01


@pytest.mark.parametrize("bearing, x, y, azimuth", [
    (90.0, 100.0, 0.0, 90.0),    # default: x east
    (90.0, 0.0, 100.0, 0.0),     # y north
    (0.0, 100.0, 0.0, 0.0),      # x along bearing 0: north
    (0.0, 0.0, 100.0, 270.0),    # y 90 deg counter-clockwise from x: west
    (45.0, 100.0, 0.0, 45.0),
])
def test_axes_point_where_the_bearing_says(bearing, x, y, azimuth):
    frame = GeoFrame(47.0, 8.0, 0.0, bearing)
    lat, lon, _ = frame.to_wgs84(x, y)
    dist, az = pymap3d.vincenty.vdist(47.0, 8.0, lat, lon)  # geodesic on the ellipsoid
    assert float(dist) == pytest.approx(100.0, abs=0.01)
    assert (float(az) - azimuth + 180) % 360 - 180 == pytest.approx(0.0, abs=0.01)


def test_origin_maps_to_itself():
    frame = GeoFrame(-33.86, 151.21, 58.0)
    assert frame.to_wgs84(0.0, 0.0) == pytest.approx((-33.86, 151.21, 58.0))


@pytest.mark.parametrize("text, message", [
    ("47.0", "LAT,LON"), ("47,8,1,2", "LAT,LON"), ("a,b", "numbers"), ("95,8", "latitude 95 is outside"),
    ("47,200", "longitude 200 is outside"), ("nan,8", "finite"),
])
def test_bad_origin_names_the_problem(text, message):
    with pytest.raises(MissionInputError, match=message):
        parse_origin(text)


def test_parse_origin_with_altitude_and_bearing():
    assert parse_origin("47.1, 8.2, 430", 12.5) == GeoFrame(47.1, 8.2, 430.0, 12.5)
