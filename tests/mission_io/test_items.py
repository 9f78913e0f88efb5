"""mission_io.items: the two layers of a mission and how each flavour encodes it."""

import math

import pytest

from mission_io.errors import MissionInputError
from mission_io.flavour import Flavour
from mission_io.items import (MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_SET_REVERSE, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL,
                              MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, Mission, RawItem,
                              Waypoint, float_frame, int_frame, with_flavour)

WPS = [Waypoint(47.0, 8.0, 0.0, 2.0), Waypoint(47.0001, 8.0, 0.0, None, 2.4),
       Waypoint(47.0002, 8.0, 0.0, None, 0.0, reverse=True), Waypoint(47.0003, 8.0)]


def test_ardupilot_has_its_home_at_seq_0_and_whole_second_holds():
    m = Mission.from_waypoints("ugv1", WPS, "ardupilot", home_alt_m=488.0)
    assert m.items[0].frame == MAV_FRAME_GLOBAL and m.items[0].z == 488.0
    assert [i.command for i in m.items] == [MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT,
                                            MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_SET_REVERSE, MAV_CMD_NAV_WAYPOINT,
                                            MAV_CMD_DO_SET_REVERSE, MAV_CMD_NAV_WAYPOINT]
    assert m.items[3].param1 == 2.0 and m.items[3].param4 == 0.0
    assert m.waypoints == tuple(WPS) and len(m.positions_deg()) == 4


def test_px4_has_no_home_item_and_keeps_the_hold_as_given():
    m = Mission.from_waypoints("ugv1", WPS[:2], "px4")
    assert m.flavour is Flavour.PX4 and m.items[0].command == MAV_CMD_DO_CHANGE_SPEED
    assert m.items[2].param1 == 2.4 and math.isnan(m.items[2].param4)
    back = with_flavour(m, "ardupilot")
    assert back.items[0].frame == MAV_FRAME_GLOBAL and back.waypoints == m.waypoints


def test_items_compare_as_a_vehicle_stores_them():
    a = RawItem(1, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_CMD_NAV_WAYPOINT, param1=0.1, param4=math.nan, x=1, y=2)
    b = RawItem(1, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, param1=0.10000000149, param4=math.nan, x=1, y=2)
    assert a.same_as(b) and a == RawItem(**{**a.__dict__})
    assert a.differences(RawItem(1, 6, 16, x=1, y=3), ignore=("param1", "param4")) == ["y=2/3"]
    assert int_frame(MAV_FRAME_GLOBAL_RELATIVE_ALT) == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert float_frame(MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) == MAV_FRAME_GLOBAL_RELATIVE_ALT


def test_bad_waypoints_and_missions_are_refused_in_one_line():
    with pytest.raises(MissionInputError, match="latitude_deg=91"):
        Waypoint(91.0, 8.0)
    with pytest.raises(MissionInputError, match="speed_m_s=0"):
        Waypoint(47.0, 8.0, speed_m_s=0)
    with pytest.raises(MissionInputError, match="item 0 has seq 1"):
        Mission("ugv1", "px4", (RawItem(1, 0, 16),))
    with pytest.raises(MissionInputError, match="no waypoints"):
        Mission.from_waypoints("ugv1", [], "px4")
