"""Car paths with backward stretches (mtusp.car): into a dead end and out again, checked as driven."""

from __future__ import annotations

import dataclasses

import numpy as np

from mtusp.area import Area
from mtusp.drivable import check_driven, curvature_per_m, shape_path
from mtusp.vehicle import VehicleModel

CAR = VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0)


def _dead_end() -> tuple[Area, np.ndarray]:
    """A 1.6 m wide aisle, 6 m deep, off a 3 m wide hall (0.1 m cells): a car with a 1 m turning radius
    can enter it but not turn round in it."""
    free = np.zeros((60, 120), dtype=bool)
    free[30:60, :] = True           # the hall (south), 3 m
    free[0:30, 50:66] = True        # the aisle going north from it
    area = Area(free, 0.1)
    # the taut path from the hall to the aisle's end and on east, by the aisle's corners
    wps = np.array([[1.0, 1.5], [4.9, 2.9], [5.8, 5.5], [6.7, 2.9], [11.0, 1.5]])
    return area, wps


def test_a_dead_end_is_driven_in_forward_and_out_backwards():
    area, wps = _dead_end()
    out = shape_path(area, wps, (2,), CAR)
    assert not out.undrivable and out.reverse
    assert np.allclose(out.waypoints[out.surveillance[0]], wps[2])
    report = check_driven(area, {"v": out.waypoints}, CAR, {"v": out.undrivable}, {"v": out.reverse})
    assert report.ok, report.summary()
    assert report.blocked_chords == 0 and report.curvature_violations == 0
    assert (curvature_per_m(out.waypoints, out.reverse) <= 1.0 * (1 + 1e-6)).all()
    # the change of direction is a turn of half a circle when the direction is not known
    assert curvature_per_m(out.waypoints).max() > 1.0
    # backwards from the viewpoint at the aisle's end (the first backward waypoint is the one after it)
    assert out.reverse[0] == out.surveillance[0] + 1


def test_a_car_that_cannot_reverse_gets_the_dead_end_reported():
    area, wps = _dead_end()
    forward = dataclasses.replace(CAR, can_reverse=False)
    out = shape_path(area, wps, (2,), forward)
    assert out.undrivable and not out.reverse
    assert not check_driven(area, {"v": out.waypoints}, forward, {"v": out.undrivable}).ok


def test_backward_legs_fail_the_check_of_a_vehicle_that_cannot_drive_them():
    area, wps = _dead_end()
    out = shape_path(area, wps, (2,), CAR)
    forward = dataclasses.replace(CAR, can_reverse=False)
    report = check_driven(area, {"v": out.waypoints}, forward, {}, {"v": out.reverse})
    assert not report.ok and len(report.undrivable) == len(out.reverse)


def test_a_repeated_key_point_gives_no_leg_of_no_length():
    """A polyline with a point twice over (a way routed through its own end) is driven through it once:
    a leg of no length has no heading, and the check would read it as a turn on the spot."""
    from mtusp.drivable import check_driven, shape_path
    from mtusp.vehicle import VehicleModel

    area = Area(np.ones((40, 40), dtype=bool), 0.25)
    car = VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0)
    wps = np.array([[1.0, 1.0], [5.0, 1.0], [5.0, 1.0], [5.0, 6.0], [9.0, 9.0]])
    d = shape_path(area, wps, (1, 3), car)
    legs = np.hypot(*np.diff(d.waypoints, axis=0).T)
    assert (legs > 1e-9).all() and not d.undrivable
    assert np.allclose(d.waypoints[list(d.surveillance)], wps[[1, 3]])
    assert check_driven(area, {"v": d.waypoints}, car, {}, {"v": d.reverse}).ok
