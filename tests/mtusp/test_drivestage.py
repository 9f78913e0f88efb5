"""mtusp.drivestage: every route shaped for its vehicle, the viewpoints kept under the surveillance
indices; a car's undrivable legs repaired while before the deadline, and what a passed deadline cut
said in ``cut`` with the legs still undrivable."""

from __future__ import annotations

import logging
import time

import numpy as np

from mtusp.area import Area
from mtusp.document import VehiclePlan
from mtusp.drivestage import drive_paths, drive_within
from mtusp.grid import build_graph
from mtusp.taut import taut_path
from mtusp.vehicle import VehicleModel
from tests.mtusp.halls import hall_with_a_slit

CAR = VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0)
SKID = VehicleModel(steering="skid", clearance_m=0.0)


def _through(area: Area, vid: str, start, goal) -> VehiclePlan:
    taut = np.array(taut_path(area, build_graph(area.free, area.resolution), start, goal))
    return VehiclePlan(id=vid, waypoints=np.concatenate([[[1.0, 1.0]], taut]), surveillance=(len(taut),))


def _plans(area: Area) -> tuple[VehiclePlan, VehiclePlan]:
    through_slit = _through(area, "ugv1", (3.1, 2.0), (5.1, 8.0))            # a car cannot take the slit
    open_hall = VehiclePlan(id="ugv2", waypoints=np.array([[2.0, 1.5], [6.0, 1.5], [10.0, 2.5]]),
                            surveillance=(1, 2))                             # easy for either
    return through_slit, open_hall


def _viewpoints(vp) -> np.ndarray:
    return np.asarray(vp.waypoints)[list(vp.surveillance)]


def test_a_skid_rover_keeps_its_viewpoints_and_nothing_is_cut():
    area = hall_with_a_slit()
    plans = _plans(area)
    d = drive_within(area, plans, SKID)
    assert [v.id for v in d.vehicles] == ["ugv1", "ugv2"] and d.undrivable == {} and d.cut == ()
    for before, after in zip(plans, d.vehicles):
        assert np.allclose(_viewpoints(after), _viewpoints(before))    # the indices follow the viewpoints
        assert np.allclose(after.waypoints[0], before.waypoints[0])


def test_before_the_deadline_the_car_is_repaired_round_the_wall():
    area = hall_with_a_slit()
    plans = _plans(area)
    d = drive_within(area, plans, CAR, deadline=time.monotonic() + 60.0)
    assert d.undrivable == {} and d.cut == ()
    assert np.allclose(_viewpoints(d.vehicles[0]), _viewpoints(plans[0]))
    assert d.vehicles[0].waypoints[:, 0].max() > 9.0                   # round by the opening, not the slit
    assert drive_paths(area, plans, CAR)[1] == {}


def test_a_passed_deadline_leaves_the_car_undrivable_and_says_what_it_cut(caplog):
    area = hall_with_a_slit()
    plans = _plans(area)
    with caplog.at_level(logging.WARNING, logger="mtusp.drivestage"):
        d = drive_within(area, plans, CAR, deadline=time.monotonic() - 1.0)
    assert set(d.undrivable) == {"ugv1"} and d.undrivable["ugv1"]      # ugv2 drivable: not counted
    legs = len(d.undrivable["ugv1"])
    assert d.cut == ("the car's retry of undrivable legs on 1 paths shaped after the deadline",
                     f"the car's repairs of ugv1 ({legs} legs)")
    assert np.allclose(_viewpoints(d.vehicles[0]), _viewpoints(plans[0]))   # shaped all the same
    assert any("ugv1" in r.getMessage() and "cannot be driven" in r.getMessage() for r in caplog.records)
    vehicles, undrivable = drive_paths(area, plans, CAR, deadline=time.monotonic() - 1.0)
    assert undrivable == d.undrivable and [v.id for v in vehicles] == ["ugv1", "ugv2"]
