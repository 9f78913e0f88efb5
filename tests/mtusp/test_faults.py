"""mtusp.faults: a plan's faults as places to draw, found on the grid it was checked on."""

import numpy as np

import mtusp
from mtusp.area import Area
from mtusp.document import Plan, VehiclePlan
from mtusp.drivable import check_driven, with_driven
from mtusp.faults import car_blind_spots, plan_faults
from mtusp.vehicle import VehicleModel
from mtusp.visibility import verify

FREE = np.ones((10, 10), dtype=bool)
FREE[4:6, 4:6] = False  # a 2 x 2 block in the middle (1 m cells)
CAR = VehicleModel(steering="car", turn_radius_m=2.0, clearance_m=0.0)


def _plan(waypoints, vehicle=VehicleModel(), sensor_range_m=3.0):
    return Plan(vehicles=(VehiclePlan(id="r1", waypoints=np.array(waypoints, dtype=float)),),
                sensor_range_m=sensor_range_m, alpha=1.0, vehicle=vehicle)


def test_a_leg_through_the_block_and_the_cells_no_waypoint_sees():
    area = mtusp.from_array(FREE)
    faults = plan_faults(area, _plan([[1.5, 5.0], [8.5, 5.0]]))
    assert faults.blocked == (((1.5, 5.0), (8.5, 5.0)),)
    assert faults.sharp_turns == () and faults.undrivable == ()
    assert faults.unseen is not None and faults.unseen.any() and faults.any
    assert faults.unseen_extent == tuple(area.extent)
    assert not faults.unseen[~FREE].any()  # only reachable free cells count as unseen


def test_a_clean_plan_has_no_faults():
    area = mtusp.from_array(FREE)
    plan = _plan([[1.5, 1.5], [8.5, 1.5], [8.5, 8.5], [1.5, 8.5], [1.5, 1.5]], sensor_range_m=20.0)
    report = verify(area, {"r1": plan.vehicles[0].waypoints}, 20.0, FREE)
    assert report.coverage == 1.0
    faults = plan_faults(area, plan, report)
    assert not faults.any and faults.unseen is None and faults.tightest_radius_m is None


def test_a_car_turning_sharper_than_its_radius():
    area = mtusp.from_array(FREE)
    faults = plan_faults(area, _plan([[1.5, 1.5], [3.5, 1.5], [1.5, 2.5]], vehicle=CAR, sensor_range_m=20.0))
    assert faults.sharp_turns == ((3.5, 1.5),)
    assert faults.tightest_radius_m is not None and faults.tightest_radius_m < CAR.turn_radius_m


def test_a_blind_spot_only_the_end_of_an_undrivable_leg_sees():
    free = np.ones((10, 10), dtype=bool)
    free[2:10, 3] = False  # a wall, open at the top: the cells right of it are seen from x = 5.5 only
    area = mtusp.from_array(free)
    plan = _plan([[1.5, 1.5], [5.5, 9.5]], vehicle=CAR, sensor_range_m=3.0)
    paths = {"r1": plan.vehicles[0].waypoints}
    driven = check_driven(area, paths, CAR, undrivable={"r1": ((0, 1),)})
    report = with_driven(verify(area, paths, 3.0, free), driven)
    spots = car_blind_spots(area, plan, report)
    assert len(spots) == 1 and spots[0].vehicle == "r1" and spots[0].leg == (0, 1)
    assert spots[0].waypoint_xy == (5.5, 9.5) and spots[0].cells > 0
    x0, x1, y0, y1 = spots[0].box
    assert x0 <= 5.5 <= x1 and y0 <= 9.5 <= y1 and x1 > 4.0  # round the waypoint, right of the wall too
    assert y0 > 1.5 + 1.0  # none of the cells the start sees
    assert "cannot be seen by this car" in spots[0].describe(CAR)
    assert car_blind_spots(area, _plan([[1.5, 1.5], [5.5, 9.5]]), report) == ()  # a skid plan: none


def test_a_forward_car_plan_names_the_cells_no_place_it_can_stop_at_sees():
    """The pocket of a room (one cell wide, 5 m deep, range 3 m): a forward-only car sees its far end from
    nowhere it can reach and leave; the skid rover's plan names nothing."""
    import mtusp
    from mtusp.faults import car_unseeable

    free = np.zeros((20, 20), dtype=bool)
    free[1:13, 1:13] = True
    free[13:18, 6] = True
    area = Area(free, 1.0)
    car = VehicleModel(steering="car", turn_radius_m=1.5, clearance_m=0.0, can_reverse=False)
    res = mtusp.plan(area, [(2.5, 10.5)], 3.0, iterations=5, time_limit_s=None, seed=1, vehicle=car)
    (spot,) = car_unseeable(res.area, res.targets, res.reuse)
    x0, x1, y0, y1 = spot.box
    assert spot.cells >= 1 and (x0, x1) == (6.0, 7.0) and y0 == 2.0 and y1 <= 5.0   # the pocket's far end
    assert "driving forward" in spot.describe(car)
    skid = mtusp.plan(area, [(2.5, 10.5)], 3.0, iterations=5, time_limit_s=None, seed=1)
    assert car_unseeable(skid.area, skid.targets, skid.reuse) == ()
