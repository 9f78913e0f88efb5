"""Flat-earth offsets the way ArduPilot's ``Location`` class computes them.

ArduPilot converts 1e-7 degree steps to metres with a spherical scale
(``LOCATION_SCALING_FACTOR``) and shrinks longitude by ``cos(latitude)``. The mock
uses the same arithmetic so distances it reports match what a rover would say.
"""

from __future__ import annotations

import math

# Metres per 1e-7 degree of latitude (ArduPilot's LOCATION_SCALING_FACTOR).
_M_PER_E7 = 0.011131884502145034


def _lon_scale(lat_e7: float) -> float:
    return max(math.cos(math.radians(lat_e7 * 1e-7)), 0.01)


def offset_ne_m(lat0_e7: float, lon0_e7: float, lat1_e7: float, lon1_e7: float) -> tuple[float, float]:
    """North and east metres from point 0 to point 1 (lat/lon in 1e-7 degrees)."""
    north_m = (lat1_e7 - lat0_e7) * _M_PER_E7
    east_m = (lon1_e7 - lon0_e7) * _M_PER_E7 * _lon_scale((lat0_e7 + lat1_e7) / 2.0)
    return north_m, east_m


def move_e7(lat_e7: float, lon_e7: float, north_m: float, east_m: float) -> tuple[float, float]:
    """The point ``north_m``/``east_m`` metres from (lat_e7, lon_e7), in 1e-7 degrees (floats)."""
    new_lat = lat_e7 + north_m / _M_PER_E7
    new_lon = lon_e7 + east_m / (_M_PER_E7 * _lon_scale((lat_e7 + new_lat) / 2.0))
    return new_lat, new_lon
