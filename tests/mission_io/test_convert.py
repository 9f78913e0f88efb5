import math

import pytest

from mission_io.convert import plan_to_missions
from mission_io.errors import MissionInputError
from mission_io.geodesy import GeoFrame
from mission_io.items import (MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL,
                              MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, Mission, Waypoint)

FRAME = GeoFrame(47.0, 8.0, 400.0)


def test_ardupilot_mission_has_home_speed_then_every_waypoint(small_plan):
    m = plan_to_missions(small_plan, FRAME, "ardupilot", speed_m_s=2.0, dwell_s=5.0)
    assert list(m) == ["ugv1", "ugv2"]
    items = m["ugv1"].items
    # home, DO_CHANGE_SPEED, 4 waypoints (the start included)
    assert [i.command for i in items] == [MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_CHANGE_SPEED] + [MAV_CMD_NAV_WAYPOINT] * 4
    assert [i.seq for i in items] == list(range(6))
    home = items[0]
    assert home.frame == MAV_FRAME_GLOBAL and (home.x, home.y) == (470000000, 80000000)
    assert home.z == pytest.approx(400.0, abs=1e-3)
    assert items[1].param1 == 1.0 and items[1].param2 == 2.0 and items[1].param3 == -1.0
    wps = items[2:]
    assert all(i.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and i.z == 0.0 for i in wps)
    # surveillance [1, 3] dwell 5 s; others 0
    assert [i.param1 for i in wps] == [0.0, 5.0, 0.0, 5.0]
    assert all(i.param4 == 0.0 for i in wps)  # ArduPilot keeps no yaw: 0 is what it reads back
    # by hand: 100 m east at 47 N is 100 / (cos(47) * 111.32 km) ~ 0.0013147 deg of longitude
    assert (wps[1].x, wps[1].y) == (470000000, 80013147)
    # 100 m north is ~0.0008995 deg of latitude
    assert wps[3].x == 470008995 and wps[3].y == 80000000


def test_px4_has_no_home_and_no_speed_item_without_speed(small_plan):
    m = plan_to_missions(small_plan, FRAME, "px4")["ugv2"]
    assert len(m.items) == 3
    assert all(i.command == MAV_CMD_NAV_WAYPOINT for i in m.items)
    assert [i.param1 for i in m.items] == [0.0, 0.0, 0.0]  # no dwell asked
    assert all(math.isnan(i.param4) for i in m.items)  # PX4: yaw NaN = keep the heading mode
    assert m.home == Waypoint(m.waypoints[0].latitude_deg, m.waypoints[0].longitude_deg)
    assert m.positions_deg()[0] == pytest.approx((47.0000899, 8.0001315), abs=1e-7)


def test_semantic_layer_decodes_back_from_raw(small_plan):
    m = plan_to_missions(small_plan, FRAME, "ardupilot", speed_m_s=1.5, dwell_s=3.0)["ugv1"]
    again = Mission("ugv1", "ardupilot", m.items)
    assert [w.hold_s for w in again.waypoints] == [0.0, 3.0, 0.0, 3.0]
    assert again.waypoints[0].speed_m_s == 1.5
    assert again.items == m.items


def test_only_the_typed_plan_document_is_converted(small_plan):
    # a bad plan file is refused when it is read (tests/mtusp/test_document.py), not here
    with pytest.raises(MissionInputError, match="Plan.from_json"):
        plan_to_missions(small_plan.to_json(), FRAME)


@pytest.mark.parametrize("kwargs, message", [
    ({"flavour": "inav"}, "flavour"), ({"speed_m_s": 0.0}, "speed_m_s"), ({"dwell_s": -1.0}, "dwell_s"),
])
def test_bad_options_are_refused(small_plan, kwargs, message):
    with pytest.raises(MissionInputError, match=message):
        plan_to_missions(small_plan, FRAME, **kwargs)


def test_ardupilot_hold_time_is_whole_seconds(small_plan):
    m = plan_to_missions(small_plan, FRAME, "ardupilot", dwell_s=2.6)["ugv1"]
    assert [i.param1 for i in m.items[1:]] == [0.0, 3.0, 0.0, 3.0]
    px4 = plan_to_missions(small_plan, FRAME, "px4", dwell_s=2.6)["ugv1"]
    assert [i.param1 for i in px4.items] == [0.0, 2.6, 0.0, 2.6]


def test_backward_waypoints_are_wrapped_in_do_set_reverse(small_plan):
    import dataclasses

    from mission_io.items import MAV_CMD_DO_SET_REVERSE, items_to_waypoints

    ugv1 = dataclasses.replace(small_plan.vehicles[0], reverse=(2,))          # the leg 1 -> 2 backwards
    ugv2 = dataclasses.replace(small_plan.vehicles[1], reverse=tuple(range(1, len(small_plan.vehicles[1].waypoints))))
    plan = dataclasses.replace(small_plan, vehicles=(ugv1, ugv2))
    m = plan_to_missions(plan, FRAME, "ardupilot")
    items = m["ugv1"].items
    cmds = [i.command for i in items]
    # home, wp0, wp1, REVERSE 1, wp2, REVERSE 0, wp3
    assert cmds == [MAV_CMD_NAV_WAYPOINT] * 3 + [MAV_CMD_DO_SET_REVERSE, MAV_CMD_NAV_WAYPOINT,
                                                MAV_CMD_DO_SET_REVERSE, MAV_CMD_NAV_WAYPOINT]
    assert [items[3].param1, items[5].param1] == [1.0, 0.0]
    assert [w.reverse for w in items_to_waypoints(items, "ardupilot")] == [False, False, True, False]
    # a mission that ends backwards is set forward again after its last waypoint
    tail = m["ugv2"].items
    assert tail[-1].command == MAV_CMD_DO_SET_REVERSE and tail[-1].param1 == 0.0
    assert [w.reverse for w in m["ugv2"].waypoints] == [False] + [True] * (len(ugv2.waypoints) - 1)
    with pytest.raises(MissionInputError, match="backwards"):
        plan_to_missions(plan, FRAME, "px4")


def _held(small_plan):
    """The small plan timed, ugv1 waiting 2 s before it leaves and 3 s at its third waypoint."""
    from mtusp.timing import timed_plan

    return timed_plan(small_plan, {"ugv1": [2.0, 0.0, 3.0, 0.0]}, separation_m=0.3)


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_a_timed_plans_holds_become_waypoint_hold_times_added_to_the_dwell(small_plan, flavour):
    m = plan_to_missions(_held(small_plan), FRAME, flavour, dwell_s=5.0)
    wps = [i for i in m["ugv1"].items if i.command == MAV_CMD_NAV_WAYPOINT and i.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT]
    # surveillance [1, 3] dwell 5 s; holds 2 s at the start (the departure offset) and 3 s at waypoint 2
    assert [i.param1 for i in wps] == [2.0, 5.0, 3.0, 5.0]
    assert [w.hold_s for w in m["ugv1"].waypoints] == [2.0, 5.0, 3.0, 5.0]
    assert [i.param1 for i in m["ugv2"].items if i.command == MAV_CMD_NAV_WAYPOINT][-3:] == [5.0, 0.0, 5.0]  # no holds


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_holds_uploaded_to_the_mock_rover_read_back(small_plan, flavour):
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.link import MavLink
    from mission_io.protocol import download_mission, upload_mission

    mission = plan_to_missions(_held(small_plan), FRAME, flavour)["ugv1"]
    with MockFleet.spawn([RoverSpec(sysid=1, flavour=flavour, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            assert upload_mission(link, 1, mission, timeout_s=0.3, retries=3).verified
            back = download_mission(link, 1, timeout_s=0.3, retries=3, flavour=flavour)
    assert [w.hold_s for w in back.waypoints] == [2.0, 0.0, 3.0, 0.0]


def test_holds_reach_mavsdks_vehicle_side_as_hold_times(small_plan, mavsdk_vehicle, mavsdk_link):
    from mission_io.protocol import upload_mission

    mission = plan_to_missions(_held(small_plan), FRAME, "px4")["ugv1"]
    before = len(mavsdk_vehicle.incoming)
    assert upload_mission(mavsdk_link, 1, mission, timeout_s=0.5, retries=3).verified
    result, items = mavsdk_vehicle.wait_missions(before + 1)[-1]
    assert int(result) == 1
    assert [(it.command, it.param1) for it in items] == [(MAV_CMD_NAV_WAYPOINT, h) for h in (2.0, 0.0, 3.0, 0.0)]
