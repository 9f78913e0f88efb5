"""The autopilot's telemetry as the bridge's status fields: one MAVLink message at a time.

:func:`update_fields` turns HEARTBEAT (mode, armed), GLOBAL_POSITION_INT (position, speed,
heading), GPS_RAW_INT (fix type, satellites, horizontal accuracy), SYS_STATUS and
BATTERY_STATUS (voltage, percent), EKF_STATUS_REPORT (flags), MISSION_CURRENT and a
STATUSTEXT reporting a collision or crash (``fault``) into the
keyword fields of :class:`fleet.records.VehicleStatus`. ArduPilot sends SYS_STATUS and
GPS_RAW_INT in its EXTENDED_STATUS stream and BATTERY_STATUS in EXTRA3 (1 Hz each on a fresh
link); PX4 sends SYS_STATUS, GPS_RAW_INT and BATTERY_STATUS on its own. Unknown values
(MAVLink's sentinels: -1, 65535, 255, UINT16_MAX voltages) become None, never a number.
"""

from __future__ import annotations

import enum
from typing import Any

UINT16_UNKNOWN = 65535
SATELLITES_UNKNOWN = 255


class GpsFix(enum.IntEnum):
    """MAVLink GPS_FIX_TYPE."""

    NO_GPS = 0
    NO_FIX = 1
    FIX_2D = 2
    FIX_3D = 3
    DGPS = 4
    RTK_FLOAT = 5
    RTK_FIXED = 6
    STATIC = 7
    PPP = 8


FIX_NAMES = {GpsFix.NO_GPS: "no GPS", GpsFix.NO_FIX: "no fix", GpsFix.FIX_2D: "2D", GpsFix.FIX_3D: "3D",
             GpsFix.DGPS: "DGPS", GpsFix.RTK_FLOAT: "RTK float", GpsFix.RTK_FIXED: "RTK fixed",
             GpsFix.STATIC: "static", GpsFix.PPP: "PPP"}


def fix_name(fix_type: int | None) -> str:
    """"3D", "RTK fixed", "no fix" ... for a GPS_FIX_TYPE; "-" when none was heard."""
    if fix_type is None:
        return "-"
    try:
        return FIX_NAMES[GpsFix(int(fix_type))]
    except ValueError:
        return f"fix {fix_type}"


def update_fields(fields: dict[str, Any], msg, frame) -> None:
    """Fold one autopilot message into ``fields`` (VehicleStatus keyword arguments); ``frame`` is
    the run's :class:`mission_io.geodesy.GeoFrame` (positions in map metres)."""
    handler = _HANDLERS.get(msg.get_type())
    if handler is not None:
        handler(fields, msg, frame)


def _heartbeat(f: dict, msg, frame) -> None:
    from pymavlink import mavutil

    armed = bool(msg.base_mode & 128)  # MAV_MODE_FLAG_SAFETY_ARMED
    if armed and not f.get("armed") and f.get("fault"):
        f["fault"] = ""                # armed again: the collision or crash is dealt with
    f["armed"] = armed
    try:
        f["mode"] = mavutil.mode_string_v10(msg)
    except Exception:
        f["mode"] = str(msg.custom_mode)


def _global_position(f: dict, msg, frame) -> None:
    lat, lon = msg.lat / 1e7, msg.lon / 1e7
    f["latitude_deg"], f["longitude_deg"] = lat, lon
    f["altitude_m"] = msg.alt / 1000.0
    x, y = frame.from_wgs84(lat, lon)
    f["x_m"], f["y_m"] = round(float(x), 3), round(float(y), 3)
    f["ground_speed_m_s"] = round((msg.vx ** 2 + msg.vy ** 2) ** 0.5 / 100.0, 3)
    if msg.hdg != UINT16_UNKNOWN:
        f["heading_deg"] = msg.hdg / 100.0


def _gps_raw(f: dict, msg, frame) -> None:
    f["gps_fix_type"] = int(msg.fix_type)
    sats = int(msg.satellites_visible)
    f["gps_satellites"] = None if sats == SATELLITES_UNKNOWN else sats
    h_acc_mm = int(getattr(msg, "h_acc", 0) or 0)  # MAVLink 2 extension; 0: not given
    f["gps_h_acc_m"] = h_acc_mm / 1000.0 if h_acc_mm > 0 else None


def _sys_status(f: dict, msg, frame) -> None:
    f["battery_remaining_pct"] = None if msg.battery_remaining < 0 else float(msg.battery_remaining)
    f["battery_voltage_v"] = None if msg.voltage_battery == UINT16_UNKNOWN else msg.voltage_battery / 1000.0


def _battery_status(f: dict, msg, frame) -> None:
    """The first battery's cells summed (as ArduPilot fills them: the whole pack in cell 0, the rest
    65535); only where SYS_STATUS gave no value, which stays the primary source."""
    if int(getattr(msg, "id", 0)) != 0:
        return
    cells = [v for v in msg.voltages if v != UINT16_UNKNOWN]
    if f.get("battery_voltage_v") is None and cells:
        f["battery_voltage_v"] = sum(cells) / 1000.0
    if f.get("battery_remaining_pct") is None and msg.battery_remaining >= 0:
        f["battery_remaining_pct"] = float(msg.battery_remaining)


def _ekf_status(f: dict, msg, frame) -> None:
    f["ekf_flags"] = int(msg.flags)


FAULT_PREFIXES = ("Collision", "Crash")
_SEVERITY_CRITICAL = 2   # MAV_SEVERITY_CRITICAL; EMERGENCY 0 and ALERT 1 are worse


def fault_text(msg) -> str:
    """A STATUSTEXT that reports a collision (the mock fleet's "Collision with system N ...") or a
    crash (ArduPilot Rover's crash check, "Crash: Going to HOLD"), as its text; "" for any other."""
    text = str(getattr(msg, "text", "")).rstrip("\x00").strip()
    return text if msg.severity <= _SEVERITY_CRITICAL and text.startswith(FAULT_PREFIXES) else ""


def _statustext(f: dict, msg, frame) -> None:
    """The first collision or crash report is the status' ``fault`` until the rover is armed again."""
    fault = fault_text(msg)
    if fault and not f.get("fault"):
        f["fault"] = fault


def _mission_current(f: dict, msg, frame) -> None:
    f["mission_seq_current"] = int(msg.seq)


_HANDLERS = {"HEARTBEAT": _heartbeat, "GLOBAL_POSITION_INT": _global_position, "GPS_RAW_INT": _gps_raw,
             "SYS_STATUS": _sys_status, "BATTERY_STATUS": _battery_status,
             "EKF_STATUS_REPORT": _ekf_status, "MISSION_CURRENT": _mission_current, "STATUSTEXT": _statustext}
