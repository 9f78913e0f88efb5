"""ArduPilot Rover 4.7 as the mock plays it (measured on Rover SITL where the comments say so).

Modes: Rover/mode.h's custom_mode numbers; it boots in INITIALISING, then its INITIAL_MODE
(MANUAL). base_mode as GCS_MAVLINK_Rover::base_mode sets it. Missions: AP_Mission keeps home in
slot 0 and stores items as they arrive ("in place"); the item requests are the deprecated float
MISSION_REQUEST, re-sent after 1 s, the upload cancelled after 8 s. ModeAuto's mission change
detector restarts the command being driven to. MISSION_START is "set mode AUTO". Parameters:
Rover 4.7's names and types (AP_Int8 -> INT8, AP_Int16 -> INT16, AP_Float -> REAL32).
"""

from __future__ import annotations

from fleet.mock import items as it
from fleet.mock import modes as md
from fleet.mock.fence import FENCE_TYPE_POLYGON
from fleet.mock.personality import (MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32,
                                    MAV_PARAM_TYPE_REAL32, Flavour, Personality)

# Rover/mode.h: the custom_mode numbers. INITIALISING is where Rover boots; a ground station cannot select it.
CUSTOM_MODES = {md.MANUAL: 0, md.ACRO: 1, md.STEERING: 3, md.HOLD: 4, md.LOITER: 5, md.AUTO: 10, md.RTL: 11,
                md.SMART_RTL: 12, md.GUIDED: 15, md.INITIALISING: 16}
_BY_NUMBER = {v: k for k, v in CUSTOM_MODES.items() if k != md.INITIALISING}

_I8, _I16, _I32, _F = MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32
PARAMS = (("ATC_ACCEL_MAX", _F), ("ATC_STR_RAT_MAX", _F), ("ATC_TURN_MAX_G", _F), ("BATT_CAPACITY", _I32),
          ("CRUISE_SPEED", _F), ("CRUISE_THROTTLE", _I8),
          ("AVOID_ENABLE", _I8), ("FENCE_ACTION", _I8), ("FENCE_ENABLE", _I8), ("FENCE_MARGIN", _F),
          ("FENCE_TYPE", _I8),
          ("MAV_GCS_SYSID", _I16), ("MAV_SYSID", _I16), ("MIS_RESTART", _I8), ("PSC_POS_P", _F),
          ("PSC_VEL_P", _F), ("SERVO1_FUNCTION", _I16),
          ("SERVO3_FUNCTION", _I16), ("TURN_RADIUS", _F), ("WP_ACCEL", _F), ("WP_PIVOT_ANGLE", _I16),
          ("WP_PIVOT_RATE", _I16), ("WP_RADIUS", _F), ("WP_SPEED", _F))


# Rover's FENCE_ACTION (FailsafeAction) -> the modes tried in turn; HOLD is the last resort of each
_FENCE_TRIES = {1: (md.RTL,), 2: (), 3: (md.SMART_RTL, md.RTL), 4: (md.SMART_RTL,), 6: (md.LOITER,)}
_FENCE_DISARM = 5


def fence_on(get) -> bool:
    """FENCE_ENABLE 1 and FENCE_TYPE's polygon bit (the polygon fence holds the circle items too)."""
    return get("FENCE_ENABLE") == 1 and int(get("FENCE_TYPE")) & FENCE_TYPE_POLYGON != 0


def fence_reaction(get) -> tuple[str, ...] | None:
    """Rover::fence_check's FENCE_ACTION: 0 report only, 1 RTL, 2 hold, 3 SmartRTL or RTL, 4 SmartRTL,
    5 disarm, 6 loiter (each else hold)."""
    action = int(get("FENCE_ACTION"))
    if action == _FENCE_DISARM:
        return None
    tries = _FENCE_TRIES.get(action)
    return () if tries is None else tries + (md.HOLD,)


def custom_mode(mode: str) -> int:
    return CUSTOM_MODES[mode]


def mode_from_custom(number: int, sub_mode: int | None = None) -> str | None:
    return _BY_NUMBER.get(int(number))


def base_mode(mode: str, armed: bool) -> int:
    """GCS_MAVLINK_Rover::base_mode: manual input for MANUAL/ACRO/STEERING (and while booting),
    "guided" for the autopilot modes, nothing else (HOLD is 1); measured on Rover 4.7 SITL."""
    flags = md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if mode in (md.MANUAL, md.ACRO, md.STEERING, md.INITIALISING):
        flags |= md.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    elif mode in (md.AUTO, md.GUIDED, md.LOITER, md.RTL, md.SMART_RTL):
        flags |= md.MAV_MODE_FLAG_GUIDED_ENABLED
    return flags | (md.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)


PERSONALITY = Personality(
    flavour=Flavour.ARDUPILOT,
    autopilot_id=3,                        # MAV_AUTOPILOT_ARDUPILOTMEGA
    sw_version=(4, 7, 0, 0),               # Rover 4.7.0-dev (type 0, DEV), as SITL reports
    usb_product_id=0x5740,
    gps_fix_type=6,                        # SITL's simulated GPS: RTK fixed
    home_quaternion=(float("nan"),) * 4,   # Rover 4.7 sends its home with q = NaN
    sends_ekf_status=True,
    system_status_by_mode=True,            # GCS_MAVLINK_Rover::vehicle_system_status
    custom_mode=custom_mode, mode_from_custom=mode_from_custom, base_mode=base_mode,
    modes=tuple(CUSTOM_MODES),
    boot_mode=md.MANUAL, boots_initialising=True,
    set_mode_sub_mode=False,
    no_such_mode_text="No such mode {number}",        # Rover::set_mode -> notify_no_such_mode
    mode_change_failed_text="Flight mode change failed",
    armed_text="Throttle armed", disarmed_text="Throttle disarmed",
    home_at_arming=True,                   # AP_Arming_Rover::arm: home is where the rover is armed
    mission_start_is_auto=True,
    change_speed_in_auto_only=True,        # Mode::set_desired_speed; SITL 4.7: FAILED in MANUAL, HOLD, GUIDED
    guided_by_mission_item=True,
    has_fence_and_rally=True, fence_on=fence_on, fence_reaction=fence_reaction, avoids_fence=True,
    first_mission_index=1, home_at_seq0=True, store_item=it.store_ardupilot,
    upload_commit="in_place", upload_commits=("atomic", "in_place"),
    requests_items_as_int=False, upload_retry_s=1.0, upload_cancel_s=8.0,
    upload_needs_position=True,            # SITL answers NO_SPACE while booting
    upload_done_text="Flight plan received", upload_timeout_text="Mission upload timeout",
    warns_float_request=True,              # GCS_MAVLINK::handle_mission_request, once per sender
    clear_refused_while_running=True,      # AP_Mission::clear() refuses while the mission runs
    current_skips_do_commands=True,        # AP_Mission::set_current_cmd to a do-command
    mission_current_on_change=False,       # SITL: on the stream tick, up to an interval after REACHED
    nav_commands=frozenset({16, 17, 18, 19, 20, 93, 213}),   # Rover's ModeAuto::start_command
    reports_do_items=True,                 # Rover's verify_command_callback reports do-items too
    restarts_command_on_change=True,       # ModeAuto::update's mission change detector
    params=PARAMS, params_bytewise=False, speed_params=("WP_SPEED", "CRUISE_SPEED"), radius_param="WP_RADIUS",
    stream_rates_hz=((2, 1.0), (6, 1.0), (10, 1.0), (12, 1.0)),   # Rover 4.7 SITL: every group at 1 Hz
    obeys_request_data_stream=True,
)
