"""fleet.mock.flavours.ardupilot: the personality says what ArduPilot Rover 4.7 does (measured on SITL
where the mock's comments say so)."""

from __future__ import annotations

import math

from fleet.mock import items as it
from fleet.mock import modes as md
from fleet.mock.flavours.ardupilot import CUSTOM_MODES, PERSONALITY as P


def test_the_mode_numbers_are_rovers_own():
    # Rover/mode.h
    assert P.custom_mode(md.AUTO) == 10 and P.custom_mode(md.GUIDED) == 15 and P.custom_mode(md.HOLD) == 4
    assert P.mode_from_custom(CUSTOM_MODES[md.INITIALISING], None) is None   # where it boots, never selected
    assert P.mode_from_custom(99, None) is None
    assert P.boots_initialising and P.boot_mode == md.MANUAL                  # then INITIAL_MODE
    # GCS_MAVLINK_Rover::base_mode: HOLD is custom-mode only, AUTO "guided", MANUAL manual input
    assert P.base_mode(md.HOLD, False) == md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert P.base_mode(md.AUTO, False) & md.MAV_MODE_FLAG_GUIDED_ENABLED
    assert P.base_mode(md.MANUAL, False) & md.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED


def test_it_says_it_is_ardupilot_rover_4_7():
    assert P.autopilot_id == 3                          # MAV_AUTOPILOT_ARDUPILOTMEGA
    assert P.sw_version == (4, 7, 0, 0)                 # 4.7.0-dev, as SITL reports
    assert P.gps_fix_type == 6                          # SITL's GPS: RTK fixed
    assert all(math.isnan(q) for q in P.home_quaternion)
    assert P.sends_ekf_status and P.system_status_by_mode


def test_its_mission_is_ap_missions():
    assert P.first_mission_index == 1 and P.home_at_seq0           # home in slot 0
    assert P.store_item is it.store_ardupilot
    assert P.upload_commit == "in_place" and "atomic" in P.upload_commits
    assert not P.requests_items_as_int and P.warns_float_request   # the deprecated float MISSION_REQUEST
    assert (P.upload_retry_s, P.upload_cancel_s) == (1.0, 8.0)
    assert P.upload_needs_position                                  # NO_SPACE while booting
    assert P.upload_done_text == "Flight plan received" and P.upload_timeout_text == "Mission upload timeout"
    assert P.clear_refused_while_running and P.current_skips_do_commands
    assert not P.mission_current_on_change                          # on its stream tick only
    assert P.restarts_command_on_change and P.reports_do_items


def test_its_commands_are_rovers():
    assert P.mission_start_is_auto                      # MISSION_START is "set mode AUTO"
    assert P.change_speed_in_auto_only                  # Mode::set_desired_speed
    assert P.guided_by_mission_item and P.has_fence_and_rally and P.home_at_arming
    assert P.no_such_mode_text.format(number=7) == "No such mode 7"
    assert (P.armed_text, P.disarmed_text) == ("Throttle armed", "Throttle disarmed")
    # ModeAuto::start_command: no SPLINE_WAYPOINT (82) on a rover; NAV_SET_YAW_SPEED (213) yes
    assert 82 not in P.nav_commands and 213 in P.nav_commands


def test_its_parameters_are_rover_4_7s():
    names = dict(P.params)
    assert P.speed_params == ("WP_SPEED", "CRUISE_SPEED") and P.radius_param == "WP_RADIUS"
    assert names["WP_RADIUS"] == 9 and names["MAV_SYSID"] == 4 and names["FENCE_ENABLE"] == 2   # REAL32, INT16, INT8
    assert "SYSID_THISMAV" not in names                  # gone in 4.7
    assert dict(P.stream_rates_hz) == {2: 1.0, 6: 1.0, 10: 1.0, 12: 1.0} and P.obeys_request_data_stream


def test_its_fence_acts_as_fence_enable_type_and_action_say_and_it_avoids_it():
    def get(**values):
        table = {"FENCE_ENABLE": 1, "FENCE_TYPE": 4, "FENCE_ACTION": 2, **values}
        return lambda name: table[name]
    assert P.fence_on(get()) and not P.fence_on(get(FENCE_ENABLE=0)) and not P.fence_on(get(FENCE_TYPE=2))
    assert P.fence_reaction(get(FENCE_ACTION=0)) == ()                       # report only
    assert P.fence_reaction(get(FENCE_ACTION=1)) == (md.RTL, md.HOLD)
    assert P.fence_reaction(get(FENCE_ACTION=2)) == (md.HOLD,)
    assert P.fence_reaction(get(FENCE_ACTION=5)) is None                     # disarm
    assert P.avoids_fence
