"""fleet.mock.flavours.px4: the personality says what PX4 (1.15, rover) does."""

from __future__ import annotations

from fleet.mock import items as it
from fleet.mock import modes as md
from fleet.mock.flavours.px4 import PERSONALITY as P


def test_the_mode_numbers_are_px4s_main_and_sub_modes():
    # px4_custom_mode.h: custom_mode = main << 16 | sub << 24
    assert P.custom_mode(md.AUTO) == (4 << 16) | (4 << 24)          # AUTO.MISSION
    assert P.mode_from_custom(4, 5) == md.RTL                        # main and sub given apart
    assert P.mode_from_custom(4 << 16, None) == md.HOLD              # AUTO with no sub mode: LOITER
    assert P.mode_from_custom(3 << 16, None) is None
    assert P.set_mode_sub_mode and not P.boots_initialising and P.boot_mode == md.HOLD
    assert md.INITIALISING not in P.modes and md.SMART_RTL not in P.modes


def test_it_says_it_is_px4():
    assert P.autopilot_id == 12                          # MAV_AUTOPILOT_PX4
    assert P.sw_version == (1, 15, 4, 255)
    assert P.gps_fix_type == 3
    assert P.home_quaternion == (1.0, 0.0, 0.0, 0.0)
    assert not P.sends_ekf_status and not P.system_status_by_mode


def test_its_mission_has_no_home_item_and_commits_atomically():
    assert P.first_mission_index == 0 and not P.home_at_seq0
    assert P.store_item is it.store_px4
    assert P.upload_commit == "atomic" and P.upload_commits == ("atomic",)
    assert P.requests_items_as_int and not P.warns_float_request
    assert (P.upload_retry_s, P.upload_cancel_s) == (0.25, 5.0)
    assert P.upload_done_text is None and P.upload_timeout_text == "Operation timeout"
    assert P.mission_current_on_change and not P.restarts_command_on_change and not P.reports_do_items


def test_its_commands_and_parameters():
    assert not P.mission_start_is_auto and not P.change_speed_in_auto_only
    assert not P.guided_by_mission_item and P.has_fence_and_rally and not P.home_at_arming
    assert P.no_such_mode_text is None and P.mode_change_failed_text is None
    assert (P.armed_text, P.disarmed_text) == ("Arming motors", "Disarming motors")
    assert 82 in P.nav_commands and 213 not in P.nav_commands
    assert [name for name, _ in P.params] == ["GF_ACTION", "GND_SPEED_TRIM", "MAV_SYS_ID", "NAV_ACC_RAD"]
    assert P.speed_params == ("GND_SPEED_TRIM",) and P.radius_param == "NAV_ACC_RAD"
    assert dict(P.stream_rates_hz) == {2: 1.0, 6: 5.0, 10: 5.0, 12: 0.5} and not P.obeys_request_data_stream


def test_its_geofence_acts_as_gf_action_says_with_no_enable_parameter_and_no_avoidance():
    def get(value):
        return lambda name: {"GF_ACTION": value}[name]
    assert not P.fence_on(get(0)) and all(P.fence_on(get(v)) for v in (1, 2, 3))
    assert P.fence_reaction(get(1)) == ()                    # warning: it only says so
    assert P.fence_reaction(get(2)) == (md.HOLD,)
    assert P.fence_reaction(get(3)) == (md.RTL, md.HOLD)
    assert P.fence_reaction(get(4)) is None                  # terminate: it disarms
    assert not P.avoids_fence
