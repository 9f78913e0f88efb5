"""Timed routes: arrival times from the vehicle model, holds, positions in time, the plan file's keys."""

from __future__ import annotations

import copy
import json
import math

import jsonschema
import numpy as np
import pytest

from mtusp.document import Plan, PlanDocumentError, VehiclePlan, plan_schema
from mtusp.timing import Motion, arrival_times_s, departures_s, position_at, positions_at, timed_plan, timed_route
from mtusp.vehicle import VehicleModel

SKID = Motion(speed_m_s=1.0)            # 1 m/s, 1 m/s^2, pivots over 30 degrees at 60 deg/s
CAR = Motion(speed_m_s=1.0, turns_in_place=False)


def test_a_straight_line_accelerates_cruises_and_brakes():
    # 10 m at 1 m/s with 1 m/s^2: 1 s up (0.5 m), 9 m at cruise (9 s), 1 s down: 11 s
    assert arrival_times_s(np.array([[0, 0], [10, 0]]), None, SKID) == pytest.approx([0, 11])
    # 0.5 m never reaches cruise: 2 sqrt(0.5 / 1) s
    assert arrival_times_s(np.array([[0, 0], [0.5, 0]]), None, SKID) == pytest.approx([0, 2 * math.sqrt(0.5)])
    # at 2 m/s: 2 s up (2 m), 6 m at 2 m/s (3 s), 2 s down: 7 s
    assert arrival_times_s(np.array([[0, 0], [10, 0]]), None, Motion(speed_m_s=2.0)) == pytest.approx([0, 7])


def test_a_waypoint_passed_straight_on_is_not_a_stop():
    # one run of 10 m; the middle waypoint at 5 m is passed at cruise: 1 s + 4.5 m / 1 m/s
    assert arrival_times_s(np.array([[0, 0], [5, 0], [10, 0]]), None, SKID) == pytest.approx([0, 5.5, 11])


def test_a_hold_stops_the_vehicle_and_delays_everything_after_it():
    wps = np.array([[0, 0], [5, 0], [10, 0]])
    # 5 m rest to rest: 6 s; 3 s hold; 5 m: 6 s
    assert arrival_times_s(wps, [0, 3, 0], SKID) == pytest.approx([0, 6, 15])
    # a departure offset at the start shifts the whole route
    assert arrival_times_s(wps, [2, 0, 0], SKID) == pytest.approx([0, 7.5, 13])


def test_a_skid_rover_turns_in_place_a_car_drives_on():
    wps = np.array([[0, 0], [5, 0], [5, 5]])
    # 90 degrees at 60 deg/s = 1.5 s between the two 6 s legs
    assert arrival_times_s(wps, None, SKID) == pytest.approx([0, 6, 13.5])
    # a turn of 20 degrees is under the pivot angle: no stop
    shallow = np.array([[0, 0], [5, 0], [5 + 5 * math.cos(math.radians(20)), 5 * math.sin(math.radians(20))]])
    assert arrival_times_s(shallow, None, SKID) == pytest.approx([0, 5.5, 11])
    # the car's dense arcs are one run (its turns are in the waypoints)
    assert arrival_times_s(wps, None, CAR) == pytest.approx([0, 5.5, 11])


def test_position_is_linear_between_departure_and_arrival_and_stands_during_holds():
    vp = timed_route(VehiclePlan(id="a", waypoints=np.array([[0, 0], [5, 0], [10, 0]])), SKID, [0, 3, 0])
    assert vp.times_s == (0.0, 6.0, 15.0)
    assert vp.holds_s == (0.0, 3.0, 0.0)
    assert list(departures_s(vp)) == [0.0, 9.0, 15.0]
    assert position_at(vp, -1.0) == (0.0, 0.0)
    assert position_at(vp, 3.0) == pytest.approx((2.5, 0.0))
    assert position_at(vp, 7.0) == (5.0, 0.0)          # holding
    assert position_at(vp, 12.0) == pytest.approx((7.5, 0.0))
    assert position_at(vp, 99.0) == (10.0, 0.0)        # after the end
    assert positions_at(vp, [0.0, 6.0, 9.0, 15.0]).tolist() == [[0, 0], [5, 0], [5, 0], [10, 0]]


def test_a_parked_vehicle_is_timed_and_stays_put():
    vp = timed_route(VehiclePlan(id="p", waypoints=np.array([[1.0, 2.0]])), SKID)
    assert vp.times_s == (0.0,) and vp.holds_s is None
    assert position_at(vp, 5.0) == (1.0, 2.0)


def test_untimed_routes_are_named_when_a_position_is_asked():
    with pytest.raises(ValueError, match="not timed"):
        position_at(VehiclePlan(id="u", waypoints=np.array([[0, 0], [1, 0]])), 0.5)


def _plan() -> Plan:
    a = VehiclePlan(id="a", waypoints=np.array([[0.5, 0.5], [5.5, 0.5], [5.5, 4.5]]), surveillance=(2,))
    b = VehiclePlan(id="b", waypoints=np.array([[0.5, 1.5], [0.5, 6.5]]), surveillance=(1,))
    return Plan(vehicles=(a, b), sensor_range_m=4.0, alpha=1.0, vehicle=VehicleModel(robot_radius_m=0.3))


def test_a_timed_plan_round_trips_validates_and_reports_its_makespan_in_seconds():
    plan = timed_plan(_plan(), {"b": [2, 0]}, separation_m=0.3)
    data = plan.to_json()
    jsonschema.Draft7Validator(plan_schema()).validate(data)
    assert data["separation_m"] == 0.3
    assert data["vehicles"][0]["times_s"] == [0.0, 6.0, 12.5]  # 5 m (6 s), 90 degree pivot (1.5 s), 4 m (5 s)
    assert "holds_s" not in data["vehicles"][0]               # written only when some hold > 0
    assert data["vehicles"][1]["holds_s"] == [2.0, 0.0]
    assert data["objective"]["makespan_s"] == pytest.approx(12.5)
    back = Plan.from_json(json.loads(json.dumps(data)))
    assert back == plan and back.separation_m == 0.3 and back.makespan_s == pytest.approx(12.5)


def test_an_old_plan_without_the_keys_reads_as_untimed():
    data = _plan().to_json()
    assert "times_s" not in data["vehicles"][0] and "separation_m" not in data
    back = Plan.from_json(data)
    assert back.vehicles[0].times_s is None and back.separation_m is None and back.makespan_s is None
    assert "makespan_s" not in back.to_json()["objective"]


@pytest.mark.parametrize("edit, path", [
    (lambda d: d["vehicles"][0].update(times_s=[0.0, 1.0]), r"vehicles\[0\]\.times_s: has 2 entries for 3"),
    (lambda d: d["vehicles"][0].update(times_s=[0.5, 1.0, 2.0]), r"vehicles\[0\]\.times_s\[0\]"),
    (lambda d: d["vehicles"][0].update(times_s=[0.0, 3.0, 2.0]), r"vehicles\[0\]\.times_s\[2\]"),
    (lambda d: d["vehicles"][0].update(holds_s=[0.0, -1.0, 0.0]), r"vehicles\[0\]\.holds_s\[1\]"),
    (lambda d: d["vehicles"][1].update(holds_s=[9.0, 0.0]), r"vehicles\[1\]\.times_s\[1\]"),
    (lambda d: d["vehicles"][1].pop("times_s"), r"vehicles\[1\]\.holds_s: needs times_s"),
    (lambda d: d.update(separation_m=-0.1), r"separation_m"),
    (lambda d: d["objective"].update(makespan_s=1.0), r"objective\.makespan_s: 1 s disagrees with the times"),
])
def test_bad_timing_in_a_file_is_named(edit, path):
    data = copy.deepcopy(timed_plan(_plan(), {"b": [2, 0]}, separation_m=0.3).to_json())
    edit(data)
    with pytest.raises(PlanDocumentError, match=path):
        Plan.from_json(data)
