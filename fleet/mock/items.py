"""Mission items as the vehicle stores them, and how each flavour reads them back.

ArduPilot does not keep a MISSION_ITEM_INT verbatim: ``AP_Mission`` packs each
command into 15 bytes, keeps only the parameters that command uses (as
``uint8``/``uint16``/``float``...), stores altitude in centimetres and keeps of the
frame only "relative altitude" and "terrain" flags. The functions here apply that
packing on upload, so a download returns exactly what a real ArduPilot Rover 4.x
would return (``*_INT`` frames as their plain numbers, dropped parameters as 0,
item 0 as home). PX4 keeps the item and reports its frame in the ``*_INT`` form on
an INT download.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Callable

# MAV_FRAME values
FRAME_GLOBAL = 0
FRAME_LOCAL_NED = 1
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11
_TO_INT_FRAME = {FRAME_GLOBAL: FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT,
                 FRAME_GLOBAL_TERRAIN_ALT: FRAME_GLOBAL_TERRAIN_ALT_INT}
_FROM_INT_FRAME = {v: k for k, v in _TO_INT_FRAME.items()}

# MAV_MISSION_RESULT values
MISSION_ACCEPTED = 0
MISSION_ERROR = 1
MISSION_UNSUPPORTED_FRAME = 2
MISSION_UNSUPPORTED = 3
MISSION_NO_SPACE = 4
MISSION_INVALID = 5
MISSION_INVALID_PARAM1 = 6
MISSION_INVALID_PARAM2 = 7
MISSION_INVALID_PARAM3 = 8
MISSION_INVALID_PARAM4 = 9
MISSION_INVALID_PARAM5_X = 10
MISSION_INVALID_PARAM6_Y = 11
MISSION_INVALID_PARAM7 = 12
MISSION_INVALID_SEQUENCE = 13
MISSION_DENIED = 14
MISSION_OPERATION_CANCELLED = 15

# MAV_CMD ids the mock drives
CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_DELAY = 93
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_REVERSE = 194

LOCATION_ALT_MAX_M = 83000


@dataclass(frozen=True)
class MissionItem:
    """A mission item in MISSION_ITEM_INT form (x/y are lat/lon in 1e-7 degrees)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = 0

    @classmethod
    def from_msg(cls, msg) -> "MissionItem":
        """From a MISSION_ITEM_INT, or a MISSION_ITEM converted the way ArduPilot does."""
        if msg.get_type() == "MISSION_ITEM":
            x, y = msg.x, msg.y
            if msg.command not in (202, 203):  # digicam items carry no position
                x = int(_f32(_f32(x) * _f32(1.0e7)))
                y = int(_f32(_f32(y) * _f32(1.0e7)))
            else:
                x, y = int(x), int(y)
        else:
            x, y = msg.x, msg.y
        return cls(seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
                   autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
                   param3=msg.param3, param4=msg.param4, x=int(x), y=int(y), z=msg.z,
                   mission_type=getattr(msg, "mission_type", 0))


def _f32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _u16(value: float) -> int:
    if math.isnan(value) or value <= 0:
        return 0
    return min(int(value), 0xFFFF)


def _u8(value: float) -> int:
    if math.isnan(value) or value <= 0:
        return 0
    return int(value) & 0xFF


def _i8(value: float) -> int:
    if math.isnan(value):
        return 0
    return max(-128, min(127, int(value)))


def _i16(value: float) -> int:
    if math.isnan(value):
        return 0
    return max(-32768, min(32767, int(value)))


def _keep(value: float) -> float:
    return _f32(value)


def _zero(_value: float) -> float:
    return 0.0


def _xtrack(value: float) -> float:
    return 1.0 if value > 0 else 0.0


_P = Callable[[float], float]
# command -> converters of param1..param4 (what AP_Mission keeps, read back as float)
_AP_PARAMS: dict[int, tuple[_P, _P, _P, _P]] = {
    16: (_u16, _zero, _zero, _zero),                      # NAV_WAYPOINT: p1 = hold time (Rover)
    17: (_zero, _zero, lambda v: float(_u16(abs(v))) * (-1 if v < 0 else 1), _zero),
    18: (_u8, _zero, lambda v: float(_u16(abs(v)) & 0xFF) * (-1 if v < 0 else 1), _xtrack),
    19: (_u16, _zero, lambda v: -1.0 if v < 0 else 1.0, _xtrack),
    20: (_zero, _zero, _zero, _zero),
    21: (_u16, _zero, _zero, lambda v: -1.0 if v < 0 else 1.0),
    22: (_u16, _zero, _zero, _zero),
    30: (_u16, _zero, _zero, _zero),
    31: (_zero, lambda v: float(_u16(abs(v))) * (-1 if v < 0 else 1), _zero, _xtrack),
    82: (_u16, _zero, _zero, _zero),
    83: (_keep, _keep, _keep, _zero),
    84: (_zero, _zero, _zero, _zero),
    85: (_zero, _zero, _zero, _zero),
    92: (_u16, _zero, _zero, _zero),
    93: (_keep, _u8, _u8, _u8),
    94: (lambda v: _u16(v * 100) / 100.0, _zero, _zero, _zero),
    112: (_keep, _zero, _zero, _zero),
    114: (_keep, _zero, _zero, _zero),
    115: (_keep, _keep, _i8, _u8),
    176: (_u16, _zero, _zero, _zero),
    177: (_u16, _i16, _zero, _zero),
    178: (_u8, _keep, _keep, _zero),
    179: (_u16, _zero, _zero, _zero),
    181: (_u8, _u8, _zero, _zero),
    182: (_u8, _i16, _keep, _zero),
    183: (_u8, _u16, _zero, _zero),
    184: (_u8, _u16, _i16, _keep),
    189: (_zero, _zero, _zero, _zero),
    191: (_zero, _zero, _zero, _zero),
    194: (_u16, _zero, _zero, _zero),
    201: (_u16, _zero, _zero, _zero),
    202: (_keep, _keep, _keep, _keep),
    203: (_keep, _keep, _keep, _keep),
    205: (_keep, _keep, _keep, _zero),
    206: (_keep, _zero, _zero, _zero),
    207: (_u16, _zero, _zero, _zero),
    208: (_u16, _zero, _zero, _zero),
    210: (_u16, _zero, _zero, _zero),
    211: (_u8, _u8, _zero, _zero),
    212: (_u16, _zero, _zero, _zero),
    213: (_keep, _keep, _u8, _zero),
    215: (_u16, _zero, _zero, _zero),
    222: (_u16, _keep, _keep, _keep),
    223: (lambda v: 1.0 if v > 0 else 0.0, lambda v: 1.0 if v > 0 else 0.0, lambda v: _u16(v * 100) * 0.01, _zero),
    3000: (_u8, _zero, _zero, _zero),
    42600: (_u8, _u8, _keep, _keep),
}
KNOWN_COMMANDS = frozenset(_AP_PARAMS)

# Commands whose x/y/z are a location (AP_Mission::stored_in_location).
_IN_LOCATION = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 179, 189, 191, 201, 84, 85, 94})

# Parameters that may be NaN (AP_Mission::sanity_check_params): bit i = param i+1.
_NAN_OK = {16: 0b1000, 21: 0b1000, 22: 0b1000, 84: 0b1000, 85: 0b1100}
_PARAM_ERRORS = (MISSION_INVALID_PARAM1, MISSION_INVALID_PARAM2, MISSION_INVALID_PARAM3, MISSION_INVALID_PARAM4)


def is_location_command(command: int) -> bool:
    return command in _IN_LOCATION


def _check_params(item: MissionItem) -> int:
    nan_ok = _NAN_OK.get(item.command, 0)
    for i, value in enumerate((item.param1, item.param2, item.param3, item.param4)):
        if math.isinf(value) or (math.isnan(value) and not nan_ok & (1 << i)):
            return _PARAM_ERRORS[i]
    return MISSION_ACCEPTED


def _check_location(item: MissionItem) -> int:
    if abs(item.x) > 90 * 10**7:
        return MISSION_INVALID_PARAM5_X
    if abs(item.y) > 180 * 10**7:
        return MISSION_INVALID_PARAM6_Y
    if math.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
        return MISSION_INVALID_PARAM7
    return MISSION_ACCEPTED


def store_ardupilot(item: MissionItem) -> tuple[int, MissionItem | None]:
    """(MAV_MISSION_RESULT, the item as AP_Mission stores and will read it back)."""
    if item.command == 0:
        return MISSION_INVALID, None
    result = _check_params(item)
    if result != MISSION_ACCEPTED:
        return result, None
    convert = _AP_PARAMS.get(item.command)
    if convert is None:
        return MISSION_UNSUPPORTED, None
    p = [float(_f32(fn(v))) for fn, v in zip(convert, (item.param1, item.param2, item.param3, item.param4))]
    frame, x, y, z = FRAME_GLOBAL, 0, 0, 0.0
    if item.command in (202, 203):
        x, y, z = item.x, item.y, (_f32(item.z) if item.command == 202 else 0.0)
    if item.command in _IN_LOCATION:
        result = _check_location(item)
        if result != MISSION_ACCEPTED:
            return result, None
        if item.frame in (FRAME_MISSION, FRAME_GLOBAL, FRAME_GLOBAL_INT):
            frame = FRAME_GLOBAL
        elif item.frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
            frame = FRAME_GLOBAL_RELATIVE_ALT
        elif item.frame in (FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT):
            frame = FRAME_GLOBAL_TERRAIN_ALT
        else:
            return MISSION_UNSUPPORTED_FRAME, None
        alt_cm = int(_f32(_f32(item.z) * _f32(100.0)))  # int32 centimetres, truncated
        x, y, z = item.x, item.y, _f32(alt_cm / 100.0)
    stored = MissionItem(seq=item.seq, frame=frame, command=item.command, current=0, autocontinue=1,
                         param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=x, y=y, z=z,
                         mission_type=0)
    return MISSION_ACCEPTED, stored


def store_px4(item: MissionItem) -> tuple[int, MissionItem | None]:
    """(MAV_MISSION_RESULT, the item as the PX4 flavour keeps it: verbatim, frame in plain form)."""
    if item.command not in KNOWN_COMMANDS:
        return MISSION_UNSUPPORTED, None
    result = _check_params(item)
    if result != MISSION_ACCEPTED:
        return result, None
    frame = item.frame
    if item.command in _IN_LOCATION or item.command == CMD_NAV_RETURN_TO_LAUNCH:
        frame = _FROM_INT_FRAME.get(frame, frame)
        if frame not in (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_TERRAIN_ALT, FRAME_MISSION):
            return MISSION_UNSUPPORTED_FRAME, None
        result = _check_location(item)
        if result != MISSION_ACCEPTED:
            return result, None
    return MISSION_ACCEPTED, replace(item, frame=frame, current=0, mission_type=0,
                                     param1=_f32(item.param1), param2=_f32(item.param2),
                                     param3=_f32(item.param3), param4=_f32(item.param4), z=_f32(item.z))


def px4_readback_frame(frame: int, as_int: bool) -> int:
    """PX4 reports global frames in their ``*_INT`` form on a MISSION_ITEM_INT download."""
    return _TO_INT_FRAME.get(frame, frame) if as_int else frame


def home_item(lat_e7: int, lon_e7: int, alt_m: float) -> MissionItem:
    """What ArduPilot returns for item 0: NAV_WAYPOINT at home, absolute altitude."""
    alt_cm = int(round(alt_m * 100.0))
    return MissionItem(seq=0, frame=FRAME_GLOBAL, command=CMD_NAV_WAYPOINT, x=lat_e7, y=lon_e7,
                       z=_f32(alt_cm / 100.0))
