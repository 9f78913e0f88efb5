"""Flight modes on the wire: ArduPilot Rover custom modes and PX4 main/sub modes.

The mock works with a small set of internal modes and translates them to and
from HEARTBEAT / SET_MODE / MAV_CMD_DO_SET_MODE numbers per flavour.
"""

from __future__ import annotations

MANUAL, ACRO, STEERING, HOLD, LOITER, AUTO, RTL, SMART_RTL, GUIDED, INITIALISING = (
    "MANUAL", "ACRO", "STEERING", "HOLD", "LOITER", "AUTO", "RTL", "SMART_RTL", "GUIDED", "INITIALISING")

# ArduPilot Rover (Rover/mode.h): the custom_mode numbers. INITIALISING is where Rover boots;
# a ground station cannot select it.
ARDUPILOT_ROVER = {MANUAL: 0, ACRO: 1, STEERING: 3, HOLD: 4, LOITER: 5, AUTO: 10, RTL: 11,
                   SMART_RTL: 12, GUIDED: 15, INITIALISING: 16}
_ARDUPILOT_BY_NUMBER = {v: k for k, v in ARDUPILOT_ROVER.items() if k != INITIALISING}
# Modes that need an EKF position (Mode::requires_position)
NEEDS_POSITION = frozenset({AUTO, GUIDED, LOITER, RTL, SMART_RTL})

# PX4: custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h).
_PX4_MAIN_MANUAL, _PX4_MAIN_ACRO, _PX4_MAIN_AUTO, _PX4_MAIN_OFFBOARD, _PX4_MAIN_STABILIZED = 1, 5, 4, 6, 7
_PX4_SUB_LOITER, _PX4_SUB_MISSION, _PX4_SUB_RTL = 3, 4, 5
PX4 = {
    MANUAL: (_PX4_MAIN_MANUAL, 0),
    ACRO: (_PX4_MAIN_ACRO, 0),
    STEERING: (_PX4_MAIN_STABILIZED, 0),
    HOLD: (_PX4_MAIN_AUTO, _PX4_SUB_LOITER),
    AUTO: (_PX4_MAIN_AUTO, _PX4_SUB_MISSION),
    RTL: (_PX4_MAIN_AUTO, _PX4_SUB_RTL),
    GUIDED: (_PX4_MAIN_OFFBOARD, 0),
}
_PX4_BY_PAIR = {v: k for k, v in PX4.items()}

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128


def custom_mode(flavour: str, mode: str) -> int:
    if flavour == "ardupilot" or mode == INITIALISING:
        return ARDUPILOT_ROVER[mode]
    main, sub = PX4[mode]
    return (main << 16) | (sub << 24)


def mode_from_custom(flavour: str, number: int, sub_mode: int | None = None) -> str | None:
    """Internal mode for a custom_mode number (PX4: packed, or main + ``sub_mode``); None if unknown."""
    if flavour == "ardupilot":
        return _ARDUPILOT_BY_NUMBER.get(int(number))
    number = int(number)
    if sub_mode is not None:
        main, sub = number, int(sub_mode)
    else:
        main, sub = (number >> 16) & 0xFF, (number >> 24) & 0xFF
    if main == _PX4_MAIN_AUTO and sub == 0:
        sub = _PX4_SUB_LOITER
    return _PX4_BY_PAIR.get((main, sub))


def base_mode(mode: str, armed: bool, flavour: str = "px4") -> int:
    flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if flavour == "ardupilot":
        # GCS_MAVLINK_Rover::base_mode: manual input for MANUAL/ACRO/STEERING (and while booting),
        # "guided" for the autopilot modes, nothing else (HOLD is 1); measured on Rover 4.7 SITL.
        if mode in (MANUAL, ACRO, STEERING, INITIALISING):
            flags |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        elif mode in (AUTO, GUIDED, LOITER, RTL, SMART_RTL):
            flags |= MAV_MODE_FLAG_GUIDED_ENABLED
        return flags | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    if mode in (AUTO, RTL, SMART_RTL):
        flags |= MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
    elif mode in (GUIDED, HOLD, LOITER):
        flags |= MAV_MODE_FLAG_GUIDED_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
    else:
        flags |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if armed:
        flags |= MAV_MODE_FLAG_SAFETY_ARMED
    return flags
