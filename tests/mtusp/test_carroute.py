"""A car's way between viewpoints where the skid rover's way is not drivable (mtusp.carroute)."""

from __future__ import annotations

import numpy as np

from mtusp.area import Area
from mtusp.carroute import lattice_way
from mtusp.carsites import PoseLattice
from mtusp.document import VehiclePlan
from mtusp.drivable import check_driven, shape_path
from mtusp.drivestage import drive_paths
from mtusp.grid import build_graph
from mtusp.taut import taut_path
from mtusp.vehicle import VehicleModel
from tests.mtusp.halls import hall_with_a_slit

CAR = VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0)


def test_the_car_goes_round_where_the_skid_rover_squeezes_through():
    area = hall_with_a_slit()
    a, b = (3.1, 2.0), (5.1, 8.0)
    taut = np.array(taut_path(area, build_graph(area.free, area.resolution), a, b))
    vp = VehiclePlan(id="ugv1", waypoints=np.concatenate([[[1.0, 1.0]], taut]), surveillance=(len(taut),))
    assert shape_path(area, vp.waypoints, vp.surveillance, CAR).undrivable       # the slit: not for a car
    way = lattice_way(PoseLattice.build(area, area.free, 1.0), area, a, b, True)
    assert way is not None and way[:, 0].max() > 9.0                              # round by the opening
    (out,), undrivable = drive_paths(area, (vp,), CAR)
    assert not undrivable
    assert np.allclose(out.waypoints[out.surveillance[0]], b)                      # the viewpoint kept
    report = check_driven(area, {"ugv1": out.waypoints}, CAR, undrivable, {"ugv1": out.reverse})
    assert report.ok, report.summary()


def test_no_way_when_the_car_cannot_get_there():
    free = np.zeros((10, 30), dtype=bool)
    free[2:8, 1:10] = True          # a room
    free[5, 10:28] = True           # and a corridor one cell wide off it, with a room at its end ...
    free[2:8, 20:28] = True
    free[2:8, 15] = False           # ... cut by a wall
    area = Area(free, 0.5)
    assert lattice_way(PoseLattice.build(area, area.free, 0.5), area, (2.0, 2.5), (12.0, 2.5), True) is None
