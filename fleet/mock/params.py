"""The rover's parameters: the ones that decide how it drives, with ArduPilot Rover 4.7 names.

ArduPilot: WP_SPEED (0: use CRUISE_SPEED), CRUISE_SPEED, WP_RADIUS, WP_ACCEL (0: use
ATC_ACCEL_MAX), ATC_ACCEL_MAX, ATC_TURN_MAX_G, WP_PIVOT_ANGLE, WP_PIVOT_RATE, TURN_RADIUS,
PSC_POS_P and PSC_VEL_P (the position controller's gains, defaults 0.2 and 1.0),
SERVO1_FUNCTION / SERVO3_FUNCTION (73 and 74: skid steering, else a car), MAV_SYSID,
MAV_GCS_SYSID, MIS_RESTART, BATT_CAPACITY, FENCE_ENABLE / FENCE_TYPE / FENCE_ACTION / FENCE_MARGIN, AVOID_ENABLE (Rover's defaults 0, 6, 1, 2, 3;
the fence itself: :mod:`fleet.mock.fence`). (SYSID_THISMAV and SYSID_MYGCS do not exist in 4.7.)
Types as ArduPilot sends them: AP_Int8 -> MAV_PARAM_TYPE_INT8, AP_Int16 -> INT16, AP_Float ->
REAL32. A PARAM_VALUE answering a read or set *by name* carries param_index 65535, as
ArduPilot's does; PARAM_REQUEST_LIST and a read by index carry the index. PARAM_SET changes how
the rover drives from then on (a new speed: from the next leg). Unknown names get no answer.

PX4 flavour: MAV_SYS_ID, NAV_ACC_RAD, GND_SPEED_TRIM (driven like a skid-steered rover), GF_ACTION
(its geofence breach action, PX4's default 2: hold mode). PX4 sends an integer's bytes in the float
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE) and reads a PARAM_SET's so; ArduPilot its value.

The frame (``RoverSpec.frame``) picks the defaults of SITL's parameter files: ``"car"`` as
``MODEL=rover`` (WP_SPEED 5, CRUISE_SPEED 5, WP_RADIUS 3), ``"skid"`` as ``MODEL=rover-skid``
(WP_SPEED 3, CRUISE_SPEED 3, WP_RADIUS 3, SERVO1/3_FUNCTION 73/74); no frame: skid steering with
the mock's own defaults (2 m/s, 1 m). ``RoverSpec.speed_m_s`` / ``acceptance_radius_m`` override.
"""

from __future__ import annotations

import struct

from fleet.mock.driveparams import CAR_SPEED_LAG_S, CAR_TURN_LAG_S, POS_P, VEL_P, DriveParams
from fleet.mock.flavours import ardupilot
from fleet.mock.personality import (MAV_PARAM_TYPE_INT8, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_INT32,
                                    MAV_PARAM_TYPE_REAL32, Personality)

BY_NAME_INDEX = 65535

SKID_LEFT, SKID_RIGHT = 73, 74          # ThrottleLeft, ThrottleRight
GROUND_STEERING, THROTTLE = 26, 70

# frame -> (WP_SPEED, CRUISE_SPEED, WP_RADIUS, SERVO1_FUNCTION, SERVO3_FUNCTION)
FRAME_DEFAULTS = {
    None: (2.0, 2.0, 1.0, SKID_LEFT, SKID_RIGHT),
    "skid": (3.0, 3.0, 3.0, SKID_LEFT, SKID_RIGHT),
    "car": (5.0, 5.0, 3.0, GROUND_STEERING, THROTTLE),
}

_READ_ONLY = {"MAV_SYSID", "MAV_SYS_ID", "BATT_CAPACITY"}
_POSITIVE = {"WP_RADIUS", "NAV_ACC_RAD", "GND_SPEED_TRIM", "TURN_RADIUS", "ATC_ACCEL_MAX"}
_NON_NEGATIVE = {"FENCE_MARGIN", "WP_SPEED", "CRUISE_SPEED", "WP_ACCEL", "ATC_TURN_MAX_G", "WP_PIVOT_ANGLE", "WP_PIVOT_RATE",
                 "PSC_POS_P", "PSC_VEL_P"}
_RANGES = {"CRUISE_THROTTLE": (0, 100), "ATC_STR_RAT_MAX": (0, 1000), "MAV_GCS_SYSID": (1, 255), "MIS_RESTART": (0, 1),
           "FENCE_ENABLE": (0, 1), "FENCE_ACTION": (0, 6), "AVOID_ENABLE": (0, 7), "FENCE_TYPE": (0, 15), "GF_ACTION": (0, 5), "SERVO1_FUNCTION": (-1, 200),
           "SERVO3_FUNCTION": (-1, 200)}
# What the driving model takes for a parameter the flavour does not have (PX4: the mock's own defaults)
_FALLBACK = {"ATC_ACCEL_MAX": 1.0, "WP_ACCEL": 0.0, "ATC_TURN_MAX_G": 0.6, "WP_PIVOT_ANGLE": 60.0,
             "WP_PIVOT_RATE": 60.0, "TURN_RADIUS": 0.9, "PSC_POS_P": POS_P, "PSC_VEL_P": VEL_P,
             "SERVO1_FUNCTION": SKID_LEFT, "SERVO3_FUNCTION": SKID_RIGHT}


class ParamTable:
    """Name -> value for one rover, in the order PARAM_REQUEST_LIST sends them."""

    def __init__(self, personality: Personality, values: dict[str, float]) -> None:
        self.personality = personality
        self.flavour = self.personality.flavour
        self._kinds = dict(self.personality.params)
        self._names = [n for n, _ in self.personality.params]
        self._values = {n: float(values[n]) for n in self._names}
        self._drive: DriveParams | None = None

    @classmethod
    def for_spec(cls, spec) -> "ParamTable":
        frame = getattr(spec, "frame", None)
        wp_speed, cruise, radius, servo1, servo3 = FRAME_DEFAULTS[frame]
        if getattr(spec, "speed_m_s", None) is not None:
            wp_speed = cruise = float(spec.speed_m_s)
        if getattr(spec, "acceptance_radius_m", None) is not None:
            radius = float(spec.acceptance_radius_m)
        return cls.defaults(spec.personality, sysid=spec.sysid, speed_m_s=wp_speed, cruise_m_s=cruise,
                            radius_m=radius, servo1=servo1, servo3=servo3)

    @classmethod
    def defaults(cls, personality: Personality = ardupilot.PERSONALITY, *, sysid: int = 1, speed_m_s: float = 2.0,
                 cruise_m_s: float | None = None, radius_m: float = 1.0, servo1: int = SKID_LEFT,
                 servo3: int = SKID_RIGHT) -> "ParamTable":
        values = {"ATC_ACCEL_MAX": 1.0, "ATC_STR_RAT_MAX": 120.0, "CRUISE_THROTTLE": 50, "ATC_TURN_MAX_G": 0.6, "BATT_CAPACITY": 3300, "MAV_GCS_SYSID": 255,
                  "AVOID_ENABLE": 3, "FENCE_ACTION": 1, "FENCE_ENABLE": 0, "FENCE_MARGIN": 2.0, "FENCE_TYPE": 6,
                  "MAV_SYSID": sysid, "MIS_RESTART": 0, "PSC_POS_P": POS_P, "PSC_VEL_P": VEL_P,
                  "SERVO1_FUNCTION": servo1, "SERVO3_FUNCTION": servo3,
                  "TURN_RADIUS": 0.9, "WP_ACCEL": 0.0, "WP_PIVOT_ANGLE": 60, "WP_PIVOT_RATE": 60,
                  "WP_RADIUS": radius_m, "WP_SPEED": speed_m_s,
                  "CRUISE_SPEED": speed_m_s if cruise_m_s is None else cruise_m_s,
                  "GF_ACTION": 2, "GND_SPEED_TRIM": speed_m_s, "MAV_SYS_ID": sysid, "NAV_ACC_RAD": radius_m}
        return cls(personality, values)

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> list[str]:
        return list(self._names)

    def get(self, name: str) -> float:
        return self._values[name]

    def kind(self, name: str) -> int:
        return self._kinds[name]

    def set(self, name: str, value: float) -> bool:
        """Store ``value`` if ``name`` is writable and the value valid; True if it was stored."""
        if name not in self._values or name in _READ_ONLY or value != value:
            return False
        if name in _POSITIVE and not value > 0:
            return False
        if name in _NON_NEGATIVE and value < 0:
            return False
        if name in _RANGES and not _RANGES[name][0] <= value <= _RANGES[name][1]:
            return False
        if self._kinds[name] != MAV_PARAM_TYPE_REAL32:
            value = float(int(value))
        self._values[name] = float(value)
        self._drive = None
        return True

    def speed_m_s(self) -> float:
        """The waypoint speed in force: the first of the flavour's speed parameters that is > 0
        (ArduPilot: WP_SPEED, or CRUISE_SPEED when WP_SPEED is 0; PX4: GND_SPEED_TRIM)."""
        *first, last = self.personality.speed_params
        for name in first:
            if self._values[name] > 0:
                return self._values[name]
        return max(self._values[last], 0.05)

    def radius_m(self) -> float:
        return self._values[self.personality.radius_param]

    def _value(self, name: str) -> float:
        return self._values.get(name, _FALLBACK[name])

    def skid(self) -> bool:
        return self._value("SERVO1_FUNCTION") == SKID_LEFT and self._value("SERVO3_FUNCTION") == SKID_RIGHT

    def drive(self) -> DriveParams:
        """What the driving model needs, rebuilt after every change."""
        if self._drive is None:
            v = self._value
            atc_accel = v("ATC_ACCEL_MAX")
            accel = v("WP_ACCEL") if v("WP_ACCEL") > 0 else atc_accel
            skid = self.skid()
            lags = {} if skid else {"speed_lag_s": CAR_SPEED_LAG_S, "turn_lag_s": CAR_TURN_LAG_S}
            self._drive = DriveParams(
                skid=skid, speed_m_s=self.speed_m_s(), radius_m=self.radius_m(), accel_m_s2=min(accel, atc_accel),
                turn_max_g=v("ATC_TURN_MAX_G"), pivot_angle_deg=v("WP_PIVOT_ANGLE"),
                pivot_rate_deg_s=v("WP_PIVOT_RATE"), turn_radius_m=v("TURN_RADIUS"), speed_accel_m_s2=atc_accel,
                pos_p=v("PSC_POS_P"), vel_p=v("PSC_VEL_P"), **lags)
        return self._drive


# ------------------------------------------------------------------- MAVLink
_INT_FORMATS = {MAV_PARAM_TYPE_INT8: "<b", MAV_PARAM_TYPE_INT16: "<h", MAV_PARAM_TYPE_INT32: "<i"}


def _wire(table: ParamTable, name: str) -> float:
    """The float that carries ``name``'s value: an integer's bytes where the flavour sends them so (PX4)."""
    fmt = _INT_FORMATS.get(table.kind(name)) if table.personality.params_bytewise else None
    if fmt is None:
        return table.get(name)
    return struct.unpack("<f", struct.pack(fmt, int(table.get(name))).ljust(4, b"\0"))[0]


def _from_wire(table: ParamTable, name: str, value: float) -> float:
    fmt = _INT_FORMATS.get(table.kind(name)) if table.personality.params_bytewise else None
    if fmt is None:
        return float(value)
    return float(struct.unpack(fmt, struct.pack("<f", value)[:struct.calcsize(fmt)])[0])


def _value_msg(rover, name: str, index: int):
    table: ParamTable = rover.param_table
    return rover.mav.param_value_encode(name.encode(), _wire(table, name), table.kind(name), len(table.names), index)


def handle(rover, msg) -> None:
    table: ParamTable = rover.param_table
    kind = msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        for i, name in enumerate(table.names):
            rover.send(_value_msg(rover, name, i))
        return
    name = msg.param_id.rstrip("\0") if isinstance(msg.param_id, str) else msg.param_id.decode().rstrip("\0")
    if kind == "PARAM_REQUEST_READ":
        if msg.param_index < 0:
            if name in table.names:
                rover.send(_value_msg(rover, name, BY_NAME_INDEX))
        elif msg.param_index < len(table.names):
            rover.send(_value_msg(rover, table.names[msg.param_index], msg.param_index))
    elif kind == "PARAM_SET":
        if name not in table.names:
            return
        if table.set(name, _from_wire(table, name, float(msg.param_value))):
            if name in table.personality.speed_params:
                rover.kin.speed_m_s = table.speed_m_s()
                rover.wp_speed_m_s = table.speed_m_s()
        rover.send(_value_msg(rover, name, BY_NAME_INDEX))
