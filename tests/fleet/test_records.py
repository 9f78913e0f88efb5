import json

import json

import pytest

from fleet.errors import RecordError
from fleet.records import Assignment, AssignmentReply, VehicleStatus


def test_status_round_trip_keeps_every_field():
    st = VehicleStatus("ugv1", 3, 123, latitude_deg=47.1, longitude_deg=8.5, altitude_m=400.0, x_m=1.5,
                       y_m=-2.0, mode="AUTO", armed=True, battery_remaining_pct=88.0, mission_item_reached=4,
                       waypoint_reached=3, plan_version=2, last_heartbeat_ns=99, heartbeat_fresh=True)
    back = VehicleStatus.from_json(st.to_json())
    assert back == st
    assert back.has_position
    assert json.loads(st.to_json())["battery_remaining_pct"] == 88.0


def test_status_rejects_missing_and_garbage():
    with pytest.raises(RecordError, match="lacks"):
        VehicleStatus.from_json(b'{"vehicle": "ugv1"}')
    with pytest.raises(RecordError, match="not JSON"):
        VehicleStatus.from_json(b"\xff\x00")
    with pytest.raises(RecordError, match="JSON object"):
        VehicleStatus.from_json(b"[1, 2]")


def test_unknown_status_fields_are_ignored_for_forward_compatibility():
    st = VehicleStatus.from_json({"vehicle": "a", "sysid": 1, "time_ns": 5, "future_field": 1})
    assert st.vehicle == "a" and st.x_m is None and not st.has_position


def test_assignment_round_trip_and_its_plan_document():
    a = Assignment.of_route("ugv2", 4, [(0, 0), (3.5, 1.0)], surveillance=[1], reason="dropout", sensor_range_m=8.0)
    back = Assignment.from_json(a.to_json())
    assert back == a
    pj = a.plan().to_json()
    assert pj["vehicles"] == [{"id": "ugv2", "waypoints": [[0.0, 0.0], [3.5, 1.0]], "surveillance": [1]}]
    assert pj["sensor_range"] == 8.0
    with pytest.raises(RecordError, match="no waypoints"):
        Assignment.of_route("ugv2", 1, [])
    assert "reverse" not in json.loads(a.to_json())            # a forward plan's payload is as before


def test_a_car_assignment_carries_its_backward_waypoints_into_the_mission():
    from mission_io import plan_to_missions
    from mission_io.geodesy import GeoFrame
    from mission_io.items import MAV_CMD_DO_SET_REVERSE

    a = Assignment.of_route("ugv2", 4, [(0, 0), (3.5, 0.0), (1.5, 0.2), (1.0, 3.0)], reverse=[2], sensor_range_m=8.0)
    back = Assignment.from_json(a.to_json())
    assert back == a and back.reverse == (2,)
    assert a.plan().to_json()["vehicles"][0]["reverse"] == [2]
    items = plan_to_missions(a.plan(), GeoFrame(47.0, 8.0, 400.0))["ugv2"].items
    assert [i.param1 for i in items if i.command == MAV_CMD_DO_SET_REVERSE] == [1.0, 0.0]


def test_reply_round_trip():
    r = AssignmentReply("ugv1", 2, False, error="denied")
    assert AssignmentReply.from_json(r.to_json()) == r


def test_an_assignment_is_a_view_of_its_plan_and_carries_the_vehicle_model_over_json():
    from mtusp.document import Plan, VehiclePlan
    from mtusp.vehicle import VehicleModel

    model = VehicleModel(speed_m_s=2.5, steering="car", turn_radius_m=1.5)
    plan = Plan(vehicles=(VehiclePlan(id="ugv1", waypoints=[(0, 0), (4, 0)]),
                          VehiclePlan(id="ugv2", waypoints=[(0, 3), (4, 3), (4, 5)], surveillance=(2,))),
                sensor_range_m=float("inf"), alpha=0.5, vehicle=model)
    a = Assignment(vehicle="ugv2", plan_version=3, document=plan, reason="dropout")
    assert a.route is plan.vehicles[1] and a.waypoints_xy == ((0.0, 3.0), (4.0, 3.0), (4.0, 5.0))
    assert a.surveillance == (2,) and a.sensor_range_m is None and a.alpha == 0.5 and a.vehicle_model == model
    payload = json.loads(a.to_json())
    assert payload["vehicle_model"] == model.to_json() and payload["sensor_range_m"] is None
    back = Assignment.from_json(a.to_json())
    assert back.vehicle_model == model and back.plan().vehicle_ids == ("ugv2",) and back.waypoints_xy == a.waypoints_xy
    assert back.plan().vehicle == model                          # the bridge's mission is made for it
    del payload["vehicle_model"]                                 # an older coordinator's payload
    assert Assignment.from_json(payload).vehicle_model == VehicleModel()
    with pytest.raises(RecordError, match="no vehicle 'ugv9'"):
        Assignment(vehicle="ugv9", plan_version=3, document=plan)


def test_an_assignment_with_an_unknown_fence_action_is_refused_where_it_enters():
    payload = json.loads(Assignment.of_route("ugv1", 1, [(0, 0), (1, 1)], keep_out=({"kind": "exclusion"},),
                                             fence="rtl").to_json())
    assert Assignment.from_json(payload).fence == "rtl"
    with pytest.raises(RecordError, match="Assignment payload: 'wall' is not a valid FenceAction"):
        Assignment.from_json({**payload, "fence": "wall"})


def test_an_assignment_made_without_a_vehicle_model_says_so_and_sends_none():
    from mtusp.vehicle import VehicleModel

    bare = Assignment.of_route("ugv1", 1, [(0, 0), (1, 1)])
    assert not bare.carries_model and "vehicle_model" not in json.loads(bare.to_json())
    assert not Assignment.from_json(bare.to_json()).carries_model
    model = VehicleModel(speed_m_s=2.0)
    given = Assignment.from_json(Assignment.of_route("ugv1", 1, [(0, 0), (1, 1)], vehicle_model=model).to_json())
    assert given.carries_model and given.vehicle_model == model
