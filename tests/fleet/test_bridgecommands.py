"""fleet.bridgecommands: the coordinator's commands answered by an in-process bridge over Zenoh
(hold/resume while driving: tests/fleet/test_bridge.py)."""

from fleet.commands import HoldAction, HoldCommand, SkipCommand, send_command


def test_a_resume_of_a_rover_not_held_does_nothing_and_bad_commands_are_named(inproc_bridge):
    session, bridge, rover = inproc_bridge
    resumed = send_command(session, HoldCommand(vehicle="ugv4", action=HoldAction.RESUME), timeout_s=10)
    assert resumed.ok and resumed.method == ""
    skip = send_command(session, SkipCommand(vehicle="ugv4", plan_version=3, to_waypoint=1), timeout_s=10)
    assert not skip.ok and "cannot skip ugv4 to waypoint 1 of plan v3 (the rover holds plan v0)" in skip.error
    held = send_command(session, HoldCommand(vehicle="ugv4", action=HoldAction.HOLD, reason="test"), timeout_s=10)
    assert held.ok and held.method == "mode"  # the mock refuses DO_PAUSE_CONTINUE, as Rover 4.7 does
    assert bridge.status().held
