"""fleet.bridgemissions: a mission's items mapped to the plan's waypoints (the bridge's "reached"),
for both flavours; the assignments themselves over Zenoh are in tests/fleet/test_bridge.py."""

import pytest

from fleet.bridgemissions import NOT_STARTED, STEP_RETRIES, waypoint_map
from fleet.errors import FleetError
from mission_io.flavour import Flavour
from mission_io.items import Mission, Waypoint

WPS = [Waypoint(47.0, 8.0, 0.0, 2.0), Waypoint(47.0001, 8.0, 0.0, None, 0.0, reverse=True), Waypoint(47.0002, 8.0)]


@pytest.mark.parametrize("flavour", list(Flavour))
def test_each_waypoint_item_maps_to_its_plan_waypoint(flavour):
    waypoints = WPS if flavour is Flavour.ARDUPILOT else [Waypoint(47.0, 8.0, 0.0, 2.0), *WPS[2:]]
    mission = Mission.from_waypoints("ugv1", waypoints, flavour)
    wmap, last = waypoint_map(mission, len(waypoints))
    nav = [i.seq for i in mission.items if i.command == 16 and not (flavour is Flavour.ARDUPILOT and i.seq == 0)]
    assert wmap == {seq: k for k, seq in enumerate(nav)} and last == mission.items[-1].seq
    assert 0 not in wmap or flavour is Flavour.PX4  # ArduPilot's seq 0 is its home: no plan waypoint


def test_a_count_that_does_not_match_the_assignment_is_refused():
    with pytest.raises(FleetError, match="has 3 waypoints, the assignment 4"):
        waypoint_map(Mission.from_waypoints("ugv1", WPS, "ardupilot"), 4)
    assert STEP_RETRIES == 8 and NOT_STARTED == "not_started"
