"""Deconfliction: holds that keep the separation within +-20 %, checked by brute force; what cannot be resolved."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from mtusp.deconflict import deconflict
from mtusp.document import Plan, VehiclePlan
from mtusp.separation import check_separation
from mtusp.vehicle import VehicleModel, rover_model
from tests.mtusp.brute_separation import brute_force_gaps, pair_sampled_window_gap

RADIUS = 0.3
SEP = 0.3


def _plan(*routes) -> Plan:
    return Plan(vehicles=tuple(VehiclePlan(id=f"v{k + 1}", waypoints=np.array(r, float)) for k, r in enumerate(routes)),
                sensor_range_m=5.0, alpha=1.0, vehicle=VehicleModel(robot_radius_m=RADIUS))


def _assert_kept(plan: Plan) -> None:
    """No conflict under +-20 % by the plan's check and by sampling the wall clock."""
    assert check_separation(plan).ok
    _, window = brute_force_gaps(plan, 0.2)
    assert window >= SEP - 0.05


def test_two_routes_crossing_at_an_intersection():
    plan = _plan([[0, 5], [10, 5]], [[5, 0], [5, 10.5]])   # v2 a little longer: v1 waits
    assert not check_separation(mtusp.timing.timed_plan(plan, separation_m=SEP)).ok
    dec = deconflict(plan, SEP)
    assert dec.report.ok and dec.order == ("v2", "v1")
    v1, v2 = dec.plan.vehicles
    assert v2.holds_s is None                     # the longest route never waits
    assert v1.holds_s[0] > 0 and float(v1.holds_s[0]).is_integer()  # whole seconds (ArduPilot keeps those)
    assert dec.makespan_s_with >= dec.makespan_s_without
    assert dec.stats_json()["holds"] == 1 and dec.stats_json()["tolerance"] == 0.2
    _assert_kept(dec.plan)


def test_head_on_in_a_one_lane_aisle_one_waits_outside_until_the_other_is_through():
    # the aisle is y = 0 from x = 0 to x = 10, one rover wide; each comes from its own side room
    east = [[-3, 2], [0, 0], [10, 0], [13, -2]]
    west = [[13, 2], [10, 0], [0, 0], [-3, -2]]
    plan = _plan(east, west)
    dec = deconflict(plan, SEP)
    assert dec.report.ok, dec.report.summary()
    waiting = [vp for vp in dec.plan.vehicles if vp.holds_s is not None]
    assert len(waiting) == 1
    (w,) = waiting
    held_at = [i for i, h in enumerate(w.holds_s) if h > 0]
    assert held_at == [0]                        # outside the aisle: at its start, not at its mouth
    other = next(vp for vp in dec.plan.vehicles if vp is not w)
    # it enters the aisle only once the other is out of it, with the 20 % margin both ways
    assert w.times_s[1] > 1.5 * other.times_s[2]
    _assert_kept(dec.plan)


def test_a_start_on_the_other_route_makes_that_vehicle_leave_first():
    # v2 is parked on v1's way out and v1's route is the longer: v1 goes first in the order, but waiting
    # cannot help v2 (it stands there), so v1 waits at its start until v2 has left
    v1 = [[2, 0], [12, 0]]   # parked 1 m behind v2, and it drives through where v2 stands
    v2 = [[3, 0], [3, 4]]
    dec = deconflict(_plan(v1, v2), SEP)
    assert dec.report.ok and dec.orders_tried == 1 and dec.order == ("v1", "v2")
    assert dec.plan.vehicles[0].holds_s[0] > 0 and dec.plan.vehicles[1].holds_s is None
    _assert_kept(dec.plan)


def test_a_vehicle_that_ends_on_the_others_way_arrives_after_it_has_passed():
    # v1 (the longer route, 21 s) ends at (5, 0) and stays; v2 passes there at 14.5 s, within the window of
    # v1's arrival: v2 cannot wait its way past a vehicle that never leaves, so v1 waits until v2 is through
    v1 = [[5, 20], [5, 0]]
    v2 = [[-9, 0], [10, 0]]
    assert not check_separation(mtusp.timing.timed_plan(_plan(v1, v2), separation_m=SEP)).ok
    dec = deconflict(_plan(v1, v2), SEP)
    assert dec.report.ok, dec.report.summary()
    first, second = dec.plan.vehicles
    assert dec.order == ("v1", "v2") and dec.orders_tried == 1
    assert first.holds_s is not None and first.holds_s[0] > 0 and second.holds_s is None
    _assert_kept(dec.plan)


def test_two_vehicles_that_swap_places_are_reported_not_hidden():
    # each is parked on the other's only way: no wait and no order resolves it
    dec = deconflict(_plan([[0, 0], [6, 0]], [[6, 0], [0, 0]]), SEP)
    assert not dec.report.ok
    assert dec.report.unresolved and "in" in dec.report.unresolved[0] and "way" in dec.report.unresolved[0]
    assert "SEPARATION 0.3 m NOT KEPT" in dec.report.summary()


def warehouse(rows: int = 16, cols: int = 22) -> mtusp.Area:
    """A small warehouse: racks 2 cells deep, aisles 2 cells wide, cross aisles at both ends, parking below."""
    free = np.zeros((rows, cols), dtype=bool)
    free[1:-1, 1:-1] = True
    for c in range(3, cols - 3, 4):
        free[2:rows - 5, c:c + 2] = False
    return mtusp.from_array(free, 1.0, name="warehouse-test")


def test_six_rovers_parked_one_metre_apart_leave_without_touching():
    area = mtusp.inflate(warehouse(), RADIUS)
    starts = [(2.5 + k, 1.5) for k in range(6)]           # side by side along the parking row, 1 m apart
    res = mtusp.plan(area, starts, 5.0, time_limit_s=None, iterations=300, seed=1,
                     vehicle=rover_model(robot_radius_m=RADIUS), separation_m=SEP)
    sep = res.report.separation
    assert res.report.ok, res.report.summary()
    assert sep.ok and sep.least_gap_m >= SEP and sep.least_gap_window_m >= SEP
    stats = res.plan.stats.extra["deconfliction"]
    assert stats["makespan_s_with"] >= stats["makespan_s_without"] > 0
    assert res.plan.separation_m == SEP and all(v.times_s is not None for v in res.plan.vehicles)
    assert res.plan.verification.extra["separation"]["ok"] is True
    assert pair_sampled_window_gap(res.plan, 0.2) >= SEP - 0.05
    assert "separation 0.3 m kept" in res.summary()


def test_without_a_separation_routes_are_timed_and_not_held():
    area = warehouse()
    res = mtusp.plan(area, [(2.5, 1.5), (3.5, 1.5)], 5.0, time_limit_s=None, iterations=50, seed=1)
    assert res.plan.separation_m is None and res.report.to_json().get("separation") is None
    assert all(v.times_s is not None and v.holds_s is None for v in res.plan.vehicles)
    assert res.plan.makespan_s == pytest.approx(max(v.times_s[-1] for v in res.plan.vehicles))


def test_parked_where_a_third_one_passes_the_waiting_one_leaves_before_that_one():
    """Four rovers parked 1-1.4 m apart (from random-64-64-20, 10 rovers, seed 6): v3 must wait for v2,
    but waiting at its start is in the way v1 drives out at once, and neither v2 nor v1 can wait for it
    without running into the others fixed before. Moving v3 up before v2 alone makes v2 wait in v1's
    way in turn (the orders went round and the check failed); moving it before v1 lets v1 wait for it."""
    v1 = [(2.5, 1.5), (3.5, 1.5), (2.5, 9.5), (3.5, 11.5)]
    v2 = [(3.5, 2.5), (5.5, 6.5), (6.5, 6.5), (10.5, 16.5)]
    v3 = [(2.5, 3.5), (5.843999, 6.208001), (6.5, 7.5), (9.5, 7.5), (11.5, 8.5), (13.5, 8.5), (14.5, 8.5),
          (14.5, 9.5), (14.5, 11.5), (17.5, 12.5), (17.5, 11.5), (23.5, 11.5)]
    v4 = [(1.5, 1.5), (9.5, 1.5), (11.5, 0.5), (13.5, 0.5), (13.5, 4.5), (14.5, 5.5), (16.5, 5.5), (16.5, 6.5),
          (17.5, 6.5), (18.241405, 7.903438), (19.5, 11.5), (21.5, 11.5), (22.5, 9.5), (21.5, 12.5), (21.5, 13.5),
          (23.5, 14.5), (24.5, 14.5), (24.5, 17.5), (25.5, 17.5), (26.5, 19.5)]
    plan = Plan(vehicles=tuple(VehiclePlan(id=f"v{k + 1}", waypoints=np.array(r, float))
                               for k, r in enumerate((v1, v2, v3, v4))),
                sensor_range_m=5.0, alpha=1.0, vehicle=rover_model(robot_radius_m=RADIUS))
    dec = deconflict(plan, SEP)
    assert dec.report.ok, dec.report.summary()
    assert dec.order.index("v3") < dec.order.index("v1") and dec.orders_tried <= 2 * 4 + 2
    assert check_separation(dec.plan).ok and pair_sampled_window_gap(dec.plan, 0.2, dt_s=0.1) >= SEP - 0.08
