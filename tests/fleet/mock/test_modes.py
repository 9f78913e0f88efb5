"""Modes on the wire: SET_MODE and DO_SET_MODE, and the heartbeat's custom mode that follows."""

from __future__ import annotations

from fleet.mock import modes as md


def test_set_mode_message_and_command(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.set_mode_send(1, 1, 0)                                     # SET_MODE MANUAL
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 0, sysid=1) is not None
    assert g.command(1, 176, 1, 4).result == 0                       # DO_SET_MODE HOLD
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 4, sysid=1) is not None


def test_every_mode_round_trips_through_its_custom_mode_number():
    for flavour, table in (("ardupilot", md.ARDUPILOT_ROVER), ("px4", md.PX4)):
        for mode in table:
            if mode == md.INITIALISING:
                continue   # where Rover boots: reported, never selected
            assert md.mode_from_custom(flavour, md.custom_mode(flavour, mode)) == mode, (flavour, mode)


def test_the_numbers_are_the_autopilots_own():
    assert md.custom_mode("ardupilot", md.AUTO) == 10 and md.custom_mode("ardupilot", md.GUIDED) == 15
    assert md.custom_mode("px4", md.AUTO) == (4 << 16) | (4 << 24)          # AUTO.MISSION
    assert md.mode_from_custom("px4", 4, 5) == md.RTL                        # main and sub given apart
    assert md.mode_from_custom("px4", 4 << 16) == md.HOLD                    # AUTO with no sub mode: LOITER
    assert md.mode_from_custom("ardupilot", md.ARDUPILOT_ROVER[md.INITIALISING]) is None
    assert md.mode_from_custom("ardupilot", 99) is None and md.mode_from_custom("px4", 3 << 16) is None


def test_base_mode_says_armed_and_custom():
    armed = md.base_mode(md.AUTO, True, "ardupilot")
    assert armed & md.MAV_MODE_FLAG_SAFETY_ARMED and armed & md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not md.base_mode(md.AUTO, False, "ardupilot") & md.MAV_MODE_FLAG_SAFETY_ARMED
