"""A handful of real parameters, so ground stations that read parameters get answers.

ArduPilot Rover names: SYSID_THISMAV, WP_RADIUS (acceptance radius), WP_SPEED and
CRUISE_SPEED (driving speed), BATT_CAPACITY; PX4: MAV_SYS_ID, NAV_ACC_RAD, GND_SPEED_TRIM.
Setting a speed or radius changes how the rover drives. Unknown names get no answer,
as on ArduPilot.
"""

from __future__ import annotations

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9

_NAMES = {
    "ardupilot": (("SYSID_THISMAV", MAV_PARAM_TYPE_INT32), ("WP_RADIUS", MAV_PARAM_TYPE_REAL32),
                  ("WP_SPEED", MAV_PARAM_TYPE_REAL32), ("CRUISE_SPEED", MAV_PARAM_TYPE_REAL32),
                  ("BATT_CAPACITY", MAV_PARAM_TYPE_INT32)),
    "px4": (("MAV_SYS_ID", MAV_PARAM_TYPE_INT32), ("NAV_ACC_RAD", MAV_PARAM_TYPE_REAL32),
            ("GND_SPEED_TRIM", MAV_PARAM_TYPE_REAL32)),
}
_READ_ONLY = {"SYSID_THISMAV", "MAV_SYS_ID", "BATT_CAPACITY"}


def _get(rover, name: str) -> float:
    if name in ("SYSID_THISMAV", "MAV_SYS_ID"):
        return float(rover.spec.sysid)
    if name in ("WP_RADIUS", "NAV_ACC_RAD"):
        return float(rover.nav.acceptance_radius_m)
    if name in ("WP_SPEED", "CRUISE_SPEED", "GND_SPEED_TRIM"):
        return float(rover.kin.speed_m_s)
    return 3300.0  # BATT_CAPACITY, mAh


def _set(rover, name: str, value: float) -> None:
    if name in ("WP_RADIUS", "NAV_ACC_RAD") and value > 0:
        rover.nav.acceptance_radius_m = value
    elif name in ("WP_SPEED", "CRUISE_SPEED", "GND_SPEED_TRIM") and value > 0:
        rover.kin.speed_m_s = value


def _value_msg(rover, index: int):
    names = _NAMES[rover.flavour]
    name, kind = names[index]
    return rover.mav.param_value_encode(name.encode(), _get(rover, name), kind, len(names), index)


def _index(rover, name: str) -> int | None:
    for i, (n, _) in enumerate(_NAMES[rover.flavour]):
        if n == name:
            return i
    return None


def handle(rover, msg) -> None:
    kind = msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        for i in range(len(_NAMES[rover.flavour])):
            rover.send(_value_msg(rover, i))
        return
    name = msg.param_id.rstrip("\0") if isinstance(msg.param_id, str) else msg.param_id.decode().rstrip("\0")
    if kind == "PARAM_REQUEST_READ":
        index = _index(rover, name) if msg.param_index < 0 else msg.param_index
        if index is not None and 0 <= index < len(_NAMES[rover.flavour]):
            rover.send(_value_msg(rover, index))
    elif kind == "PARAM_SET":
        index = _index(rover, name)
        if index is None:
            return
        if name not in _READ_ONLY:
            _set(rover, name, float(msg.param_value))
        rover.send(_value_msg(rover, index))
