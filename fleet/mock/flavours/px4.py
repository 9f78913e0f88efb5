"""PX4 (1.15, rover) as the mock plays it.

Modes: custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h); it boots holding
(AUTO.LOITER). Missions: no home item, the first item is seq 0; an upload replaces the mission
only when complete ("atomic"), items are requested with MISSION_REQUEST_INT, re-sent after 0.25 s,
the upload cancelled after 5 s; a mission stored while driving restarts at the item uploaded as
current. Parameters: MAV_SYS_ID, NAV_ACC_RAD, GND_SPEED_TRIM (driven as a skid-steered rover),
GF_ACTION (default 2, hold mode). Geofence and rally points: the mission protocol's types 1 and 2,
as ArduPilot's (:mod:`fleet.mock.fence`); a stored fence acts unless GF_ACTION is 0, a breach
takes GF_ACTION once (1 warning, 2 hold, 3 return, else hold; 4 terminate: disarm); no avoidance.
Streams: positions at 5 Hz of its own, BATTERY_STATUS at 0.5 Hz; REQUEST_DATA_STREAM is ignored.
"""

from __future__ import annotations

from fleet.mock import items as it
from fleet.mock import modes as md
from fleet.mock.personality import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, Flavour, Personality

MAIN_MANUAL, MAIN_ACRO, MAIN_AUTO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 5, 4, 6, 7
SUB_LOITER, SUB_MISSION, SUB_RTL = 3, 4, 5
MODES = {                                   # internal mode -> (main mode, sub mode)
    md.MANUAL: (MAIN_MANUAL, 0),
    md.ACRO: (MAIN_ACRO, 0),
    md.STEERING: (MAIN_STABILIZED, 0),
    md.HOLD: (MAIN_AUTO, SUB_LOITER),
    md.AUTO: (MAIN_AUTO, SUB_MISSION),
    md.RTL: (MAIN_AUTO, SUB_RTL),
    md.GUIDED: (MAIN_OFFBOARD, 0),
}
_BY_PAIR = {v: k for k, v in MODES.items()}
PARAMS = (("GF_ACTION", MAV_PARAM_TYPE_INT32), ("GND_SPEED_TRIM", MAV_PARAM_TYPE_REAL32),
          ("MAV_SYS_ID", MAV_PARAM_TYPE_INT32), ("NAV_ACC_RAD", MAV_PARAM_TYPE_REAL32))
# GF_ACTION -> the modes tried on a breach: 1 warning, 2 hold mode, 3 return mode, 4 terminate, 5 land
# (a rover holds); 0 none: the fence does not act
_GF_TRIES = {1: (), 2: (md.HOLD,), 3: (md.RTL, md.HOLD), 5: (md.HOLD,)}
_GF_TERMINATE = 4


def fence_on(get) -> bool:
    """A stored fence acts unless GF_ACTION is 0 (none); PX4 has no enable parameter."""
    return int(get("GF_ACTION")) != 0


def fence_reaction(get) -> tuple[str, ...] | None:
    action = int(get("GF_ACTION"))
    return None if action == _GF_TERMINATE else _GF_TRIES.get(action, ())


def custom_mode(mode: str) -> int:
    main, sub = MODES[mode]
    return (main << 16) | (sub << 24)


def mode_from_custom(number: int, sub_mode: int | None = None) -> str | None:
    """Packed, or main + ``sub_mode``; AUTO with no sub mode is AUTO.LOITER."""
    number = int(number)
    if sub_mode is not None:
        main, sub = number, int(sub_mode)
    else:
        main, sub = (number >> 16) & 0xFF, (number >> 24) & 0xFF
    if main == MAIN_AUTO and sub == 0:
        sub = SUB_LOITER
    return _BY_PAIR.get((main, sub))


def base_mode(mode: str, armed: bool) -> int:
    flags = md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if mode in (md.AUTO, md.RTL):
        flags |= md.MAV_MODE_FLAG_AUTO_ENABLED | md.MAV_MODE_FLAG_GUIDED_ENABLED | md.MAV_MODE_FLAG_STABILIZE_ENABLED
    elif mode in (md.GUIDED, md.HOLD):
        flags |= md.MAV_MODE_FLAG_GUIDED_ENABLED | md.MAV_MODE_FLAG_STABILIZE_ENABLED
    else:
        flags |= md.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if armed:
        flags |= md.MAV_MODE_FLAG_SAFETY_ARMED
    return flags


PERSONALITY = Personality(
    flavour=Flavour.PX4,
    autopilot_id=12,                       # MAV_AUTOPILOT_PX4
    sw_version=(1, 15, 4, 255),            # 1.15.4, FIRMWARE_VERSION_TYPE_OFFICIAL
    usb_product_id=0x0011,
    gps_fix_type=3,                        # PX4 SITL's 3D fix
    home_quaternion=(1.0, 0.0, 0.0, 0.0),
    sends_ekf_status=False,
    system_status_by_mode=False,
    custom_mode=custom_mode, mode_from_custom=mode_from_custom, base_mode=base_mode,
    modes=tuple(MODES),
    boot_mode=md.HOLD, boots_initialising=False,
    set_mode_sub_mode=True,
    no_such_mode_text=None,
    mode_change_failed_text=None,
    armed_text="Arming motors", disarmed_text="Disarming motors",
    home_at_arming=False,
    mission_start_is_auto=False,           # AUTO.MISSION, run from param1
    change_speed_in_auto_only=False,
    guided_by_mission_item=False,
    has_fence_and_rally=True, fence_on=fence_on, fence_reaction=fence_reaction, avoids_fence=False,
    first_mission_index=0, home_at_seq0=False, store_item=it.store_px4,
    upload_commit="atomic", upload_commits=("atomic",),
    requests_items_as_int=True, upload_retry_s=0.25, upload_cancel_s=5.0,
    upload_needs_position=False,
    upload_done_text=None, upload_timeout_text="Operation timeout",
    warns_float_request=False,
    clear_refused_while_running=False,
    current_skips_do_commands=False,
    mission_current_on_change=True,
    nav_commands=frozenset({16, 17, 18, 19, 20, 82, 93}),
    reports_do_items=False,
    restarts_command_on_change=False,
    params=PARAMS, params_bytewise=True, speed_params=("GND_SPEED_TRIM",), radius_param="NAV_ACC_RAD",
    stream_rates_hz=((2, 1.0), (6, 5.0), (10, 5.0), (12, 0.5)),
    obeys_request_data_stream=False,
)
