"""The autopilot's messages as status fields: real pymavlink frames, MAVLink's unknown sentinels."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from fleet.records import VehicleStatus  # noqa: E402
from fleet.telemetry import fix_name, update_fields  # noqa: E402
from mission_io.geodesy import GeoFrame  # noqa: E402

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
MAV = mavlink.MAVLink(None, 1, 1)


def _wire(msg):
    """The message as it arrives: packed and parsed again."""
    parser = mavlink.MAVLink(None, 0, 0)
    return parser.parse_char(msg.pack(MAV))


def test_gps_battery_and_ekf_become_fields_of_a_valid_status():
    f: dict = {}
    update_fields(f, _wire(MAV.gps_raw_int_encode(0, 6, 473977420, 85455940, 488000, 121, 200, 0, 0, 10,
                                                  488000, 300, 300, 0, 0, 0)), FRAME)
    update_fields(f, _wire(MAV.sys_status_encode(0, 0, 0, 0, 12600, 0, 87, 0, 0, 0, 0, 0, 0)), FRAME)
    update_fields(f, _wire(MAV.ekf_status_report_encode(831, 0, 0, 0, 0, 0)), FRAME)
    update_fields(f, _wire(MAV.heartbeat_encode(10, 3, 129, 10, 4)), FRAME)
    assert f["gps_fix_type"] == 6 and f["gps_satellites"] == 10 and f["gps_h_acc_m"] == 0.3
    assert f["battery_voltage_v"] == 12.6 and f["battery_remaining_pct"] == 87.0 and f["ekf_flags"] == 831
    assert f["armed"] and f["mode"] == "AUTO"
    st = VehicleStatus.from_json(VehicleStatus(vehicle="ugv1", sysid=1, time_ns=1, **f).to_json())
    assert st.gps_fix_type == 6 and fix_name(st.gps_fix_type) == "RTK fixed"


def test_unknown_values_are_none_and_battery_status_fills_only_gaps():
    f: dict = {}
    update_fields(f, _wire(MAV.gps_raw_int_encode(0, 1, 0, 0, 0, 65535, 65535, 0, 0, 255)), FRAME)
    assert f["gps_fix_type"] == 1 and f["gps_satellites"] is None and f["gps_h_acc_m"] is None
    update_fields(f, _wire(MAV.sys_status_encode(0, 0, 0, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0)), FRAME)
    assert f["battery_voltage_v"] is None and f["battery_remaining_pct"] is None
    cells = [12400] + [65535] * 9
    update_fields(f, _wire(MAV.battery_status_encode(0, 0, 0, 32767, cells, 0, -1, -1, 64, 0, 1)), FRAME)
    assert f["battery_voltage_v"] == 12.4 and f["battery_remaining_pct"] == 64.0
    update_fields(f, _wire(MAV.sys_status_encode(0, 0, 0, 0, 12300, 0, 60, 0, 0, 0, 0, 0, 0)), FRAME)
    update_fields(f, _wire(MAV.battery_status_encode(0, 0, 0, 32767, [11000] + [65535] * 9, 0, -1, -1, 10, 0, 1)),
                  FRAME)
    assert f["battery_voltage_v"] == 12.3 and f["battery_remaining_pct"] == 60.0   # SYS_STATUS is primary
    assert fix_name(None) == "-" and fix_name(3) == "3D" and fix_name(42) == "fix 42"
