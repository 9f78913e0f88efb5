"""The fence check as Rover does it: exclusion and inclusion zones, circles and polygons, the clearance to
the nearest fence, the closest rally point for RTL. (Uploads of fences and rally points over MAVLink:
tests/mission_io/test_fence.py, against this mock.)"""

from __future__ import annotations

import pytest

from fleet.mock import geo
from fleet.mock.fence import (CIRCLE_EXCL, CIRCLE_INCL, POLY_EXCL, POLY_INCL, RALLY, FencePoint, _polygons_whole,
                              breached, clearance_m, closest_rally_or_home)

LAT_E7, LON_E7 = 473977000, 85456000


def _at(north: float, east: float) -> tuple[float, float]:
    return geo.move_e7(LAT_E7, LON_E7, north, east)


def _square(command: int, south: float, west: float, side: float) -> list[FencePoint]:
    corners = [(south, west), (south + side, west), (south + side, west + side), (south, west + side)]
    return [FencePoint(command, 4, *map(round, _at(n, e))) for n, e in corners]


def test_an_exclusion_square_is_breached_inside_and_clear_outside_by_the_distance_to_its_edge():
    fence = _square(POLY_EXCL, 10.0, 10.0, 10.0)          # 10..20 m north and east
    assert breached(fence, *_at(15.0, 15.0)) and not breached(fence, *_at(5.0, 15.0))
    assert clearance_m(fence, *_at(5.0, 15.0)) == pytest.approx(5.0, abs=0.02)
    assert clearance_m(fence, *_at(12.0, 15.0)) == pytest.approx(-2.0, abs=0.02)


def test_an_inclusion_circle_is_breached_outside():
    fence = [FencePoint(CIRCLE_INCL, 30.0, LAT_E7, LON_E7)]
    assert not breached(fence, *_at(10.0, 20.0)) and breached(fence, *_at(0.0, 31.0))
    assert clearance_m(fence, *_at(0.0, 25.0)) == pytest.approx(5.0, abs=0.02)
    both = fence + [FencePoint(CIRCLE_EXCL, 3.0, *map(round, _at(10.0, 0.0)))]
    assert breached(both, *_at(10.0, 1.0)) and clearance_m(both, *_at(10.0, 5.0)) == pytest.approx(2.0, abs=0.02)


def test_no_fence_is_never_breached():
    assert not breached([], LAT_E7, LON_E7) and clearance_m([], LAT_E7, LON_E7) == float("inf")


def test_a_polygon_is_whole_only_with_as_many_vertices_as_it_says():
    square = _square(POLY_INCL, 0.0, 0.0, 50.0)
    assert _polygons_whole(square) and _polygons_whole(square + [FencePoint(CIRCLE_EXCL, 2.0, LAT_E7, LON_E7)])
    assert not _polygons_whole(square[:3])


def test_rtl_goes_to_the_closest_rally_point_or_home():
    home = (float(LAT_E7), float(LON_E7))
    rally = [FencePoint(RALLY, 0, *map(round, _at(100.0, 0.0))), FencePoint(RALLY, 0, *map(round, _at(0.0, 40.0)))]
    assert closest_rally_or_home(rally, *_at(5.0, 35.0), home) == tuple(map(float, map(round, _at(0.0, 40.0))))
    assert closest_rally_or_home(rally, *_at(1.0, 1.0), home) == home
    assert closest_rally_or_home([], *_at(50.0, 50.0), home) == home
