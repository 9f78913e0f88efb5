"""Ways out of a depot: first legs over a neighbour's parking place get a bend, and then waiting works."""

from __future__ import annotations

import numpy as np

import mtusp
from mtusp.deconflict import deconflict
from mtusp.departures import clear_departures
from mtusp.document import Plan, VehiclePlan
from mtusp.vehicle import VehicleModel
from tests.mtusp.brute_separation import brute_force_gaps

MODEL = VehicleModel(robot_radius_m=0.3)


def _swap() -> tuple[VehiclePlan, ...]:
    # parked 1 m apart; each leaves diagonally across the other's place
    return (VehiclePlan(id="a", waypoints=np.array([[2.5, 1.5], [6.5, 2.5], [6.5, 7.5]]), surveillance=(1, 2)),
            VehiclePlan(id="b", waypoints=np.array([[3.5, 1.5], [0.5, 2.5], [0.5, 7.5]]), surveillance=(2,)))


def _plan(vehicles) -> Plan:
    return Plan(vehicles=tuple(vehicles), sensor_range_m=5.0, alpha=1.0, vehicle=MODEL)


def test_two_rovers_leaving_across_each_others_place_cannot_be_separated_by_waiting():
    assert not deconflict(_plan(_swap()), 0.3).report.ok


def test_with_a_bend_out_of_the_depot_they_leave_one_after_the_other():
    area = mtusp.from_array(np.ones((10, 10), dtype=bool), 1.0)
    bent = clear_departures(area, _swap(), MODEL, 0.3)
    for old, new in zip(_swap(), bent):
        assert len(new.waypoints) == len(old.waypoints) + 1
        assert np.array_equal(new.waypoints[0], old.waypoints[0]) and np.array_equal(new.waypoints[2:], old.waypoints[1:])
        assert [tuple(new.waypoints[i]) for i in new.surveillance] == [tuple(old.waypoints[i]) for i in old.surveillance]
        assert all(mtusp.segment_free(area, new.waypoints[i], new.waypoints[i + 1]) for i in range(2))
    dec = deconflict(_plan(bent), 0.3)
    assert dec.report.ok, dec.report.summary()
    assert brute_force_gaps(dec.plan, 0.2)[1] >= 0.25


def test_first_legs_clear_of_the_others_and_car_paths_are_left_alone():
    area = mtusp.from_array(np.ones((10, 10), dtype=bool), 1.0)
    apart = (VehiclePlan(id="a", waypoints=np.array([[2.5, 1.5], [2.5, 8.5]])),
             VehiclePlan(id="b", waypoints=np.array([[3.5, 1.5], [3.5, 8.5]])))
    assert clear_departures(area, apart, MODEL, 0.3) == apart
    car = VehicleModel(robot_radius_m=0.3, steering="car", turn_radius_m=1.0)
    assert clear_departures(area, _swap(), car, 0.3) == _swap()
