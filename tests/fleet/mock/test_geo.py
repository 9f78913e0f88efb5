"""Flat-earth offsets as ArduPilot's Location computes them: a move and its offset agree, longitude shrinks."""

from __future__ import annotations

import math

import pytest

from fleet.mock import geo

LAT_E7, LON_E7 = 473977000.0, 85456000.0


def test_a_move_and_the_offset_back_agree():
    for north, east in ((10.0, 0.0), (0.0, 25.0), (-300.0, 120.5), (1000.0, -1000.0)):
        lat, lon = geo.move_e7(LAT_E7, LON_E7, north, east)
        assert geo.offset_ne_m(LAT_E7, LON_E7, lat, lon) == pytest.approx((north, east), abs=1e-6)


def test_a_degree_of_latitude_is_ardupilots_and_longitude_shrinks_by_the_cosine():
    north, _ = geo.offset_ne_m(0.0, 0.0, 1e7, 0.0)
    assert north == pytest.approx(111_318.845, abs=1e-2)   # LOCATION_SCALING_FACTOR x 1e7
    _, east_here = geo.offset_ne_m(LAT_E7, LON_E7, LAT_E7, LON_E7 + 1e5)
    _, east_equator = geo.offset_ne_m(0.0, LON_E7, 0.0, LON_E7 + 1e5)
    assert east_here / east_equator == pytest.approx(math.cos(math.radians(LAT_E7 * 1e-7)), rel=1e-9)
