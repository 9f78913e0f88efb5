"""The rover's GPS and battery messages, as Rover 4.7 SITL fills them (measured on SITL).

SITL's simulated GPS (fix type 6, 10 satellites, HDOP 1.21, horizontal and vertical accuracy
0.3 m) and its 3S battery (12.6 V full, SYS_STATUS and BATTERY_STATUS both carrying it: the
pack in cell 0, the other cells 65535, temperature unknown 32767, charge state OK). The mock's
battery drains while it drives, over ``RoverSpec.battery_s``, to 10.5 V (a 3S pack's usual
low-voltage failsafe); SITL's does not drain by default.
"""

from __future__ import annotations

import math

SENSORS_PRESENT, SENSORS_ENABLED, SENSORS_HEALTHY = 0x1331DC2F, 0x1221802F, 0x1331812F
SENSOR_AHRS, SENSOR_BATTERY, SENSOR_PREARM_CHECK = 0x200000, 0x2000000, 0x10000000
FULL_V, EMPTY_V = 12.6, 10.5
GPS_SATELLITES = 10
GPS_EPH, GPS_EPV = 121, 200              # HDOP, VDOP x 100
GPS_H_ACC_MM = GPS_V_ACC_MM = 300
MAV_BATTERY_CHARGE_STATE_OK, MAV_BATTERY_CHARGE_STATE_EMPTY = 1, 5
TEMPERATURE_UNKNOWN = 32767
UNUSED_CELL = 65535


def _voltage_mv(r) -> int:
    return int((EMPTY_V + (FULL_V - EMPTY_V) * r.battery_fraction()) * 1000)


def _current_ca(r) -> int:
    return 1200 if math.hypot(r.kin.vn_m_s, r.kin.ve_m_s) > 0.01 else 0


def sys_status(r):
    healthy = SENSORS_HEALTHY
    if not r.ready:
        healthy &= ~(SENSOR_AHRS | SENSOR_PREARM_CHECK)
    if r.battery_empty:
        healthy &= ~SENSOR_BATTERY
    return r.mav.sys_status_encode(SENSORS_PRESENT, SENSORS_ENABLED, healthy, 0, _voltage_mv(r), _current_ca(r),
                                   int(round(r.battery_fraction() * 100)), 0, 0, 0, 0, 0, 0)


def battery_status(r):
    """BATTERY_STATUS of battery 0 (ArduPilot's EXTRA3 stream, PX4's own)."""
    cells = [_voltage_mv(r)] + [UNUSED_CELL] * 9
    state = MAV_BATTERY_CHARGE_STATE_EMPTY if r.battery_empty else MAV_BATTERY_CHARGE_STATE_OK
    return r.mav.battery_status_encode(0, 0, 0, TEMPERATURE_UNKNOWN, cells, _current_ca(r), -1, -1,
                                       int(round(r.battery_fraction() * 100)), 0, state)


def gps_raw_int(r):
    """No fix until ready; then SITL's fix type 6 (RTK fixed), PX4 SITL's 3."""
    speed = math.hypot(r.kin.vn_m_s, r.kin.ve_m_s)
    fix = r.personality.gps_fix_type if r.ready else 1
    sats = GPS_SATELLITES if r.ready else 0
    h_acc = GPS_H_ACC_MM if r.ready else 0
    alt_mm = int(r.kin.alt_m * 1000)
    return r.mav.gps_raw_int_encode(int(r.sim_s * 1e6), fix, int(r.kin.lat_e7), int(r.kin.lon_e7), alt_mm,
                                    GPS_EPH, GPS_EPV, int(speed * 100), int(r.kin.heading_deg * 100) % 36000,
                                    sats, alt_mm, h_acc, h_acc, 0, 0, 0)
