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


def test_the_bridge_sets_the_navigation_params_of_the_assignments_vehicle_model_not_its_own(bridge_running):
    """A bridge started for one vehicle model (1.5 m/s) given an assignment whose plan is for another
    (2.5 m/s) sets the rover for the assignment's; an older coordinator's assignment, which carries no
    model, gets the bridge's own (mock rover, in-process bridge, real Zenoh over loopback)."""
    import json

    from fleet import keys
    from fleet.bridgeconfig import BridgeConfig
    from fleet.mock import MockFleet, RoverSpec
    from fleet.records import Assignment, AssignmentReply
    from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
    from mission_io.link import MavLink
    from mission_io.params import VehicleParams
    from mtusp.document import Plan, VehiclePlan
    from mtusp.vehicle import VehicleModel

    own, planned = VehicleModel(speed_m_s=1.5), VehicleModel(speed_m_s=2.5)
    route = [(0.0, 0.0), (30.0, 0.0), (30.0, 30.0)]
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))

    def assign(payload: bytes) -> AssignmentReply:
        replies = list(session.get(keys.mission("ugv4"), payload=payload, timeout=15.0))
        assert len(replies) == 1 and replies[0].ok is not None
        return AssignmentReply.from_json(replies[0].ok.payload.to_bytes())

    try:
        with MockFleet.spawn([RoverSpec(sysid=4, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
            rover = fleet.rovers[0]
            cfg = BridgeConfig("ugv4", rover.url, 4, 47.0, 8.0, zenoh=ZenohSettings(connect=(endpoint,)),
                               forward_mavlink=False, vehicle_model=own)
            with bridge_running(cfg):
                plan = Plan(vehicles=(VehiclePlan(id="ugv4", waypoints=route),), sensor_range_m=float("inf"),
                            alpha=1.0, vehicle=planned)
                reply = assign(Assignment(vehicle="ugv4", plan_version=1, document=plan, start=False).to_json())
                assert reply.ok, reply.error
                assert ("WP_SPEED", 2.5) in [(n, new) for n, _, new in reply.params_changed], reply.params_changed
                with MavLink(rover.url, source_system=252) as link:
                    link.wait_heartbeat(4, timeout=5)
                    assert VehicleParams(link, 4, timeout_s=0.3, retries=3).get("WP_SPEED") == 2.5
                older = json.loads(Assignment(vehicle="ugv4", plan_version=2, document=plan, start=False).to_json())
                del older["vehicle_model"]
                reply = assign(json.dumps(older).encode())
                assert reply.ok and [(n, new) for n, _, new in reply.params_changed] == [("WP_SPEED", 1.5)]
    finally:
        session.close()
