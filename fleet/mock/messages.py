"""The rover's own messages, each built from its state as Rover 4.7 SITL (or PX4) fills it.

HEARTBEAT, ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT, MISSION_CURRENT,
NAV_CONTROLLER_OUTPUT, HOME_POSITION, AUTOPILOT_VERSION and EKF_STATUS_REPORT here, the GPS
and battery in :mod:`fleet.mock.sensors`. :data:`BUILDERS` maps every message id the rover can
send to its builder; a builder takes the :class:`~fleet.mock.vehicle.Rover` (its ``mav`` encodes)
and returns None when the rover cannot send that message now.
"""

from __future__ import annotations

import math

from fleet.mock import geo
from fleet.mock import modes as md
from fleet.mock import sensors
from fleet.mock.navigator import COMPLETE, RUNNING, STOPPED

MAV_TYPE_GROUND_ROVER = 10
MAV_STATE_CALIBRATING, MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 2, 3, 4, 5
# MAV_PROTOCOL_CAPABILITY: MISSION_FLOAT | PARAM_FLOAT | MISSION_INT | COMMAND_INT |
# SET_POSITION_TARGET_GLOBAL_INT | MAVLINK2: only what the mock does (Rover 4.7 also says FTP, fence, rally...)
_CAPABILITIES = 1 | 2 | 4 | 8 | 256 | 8192
_MAV_CMD_NAV_LAST = 95     # AP_Mission::is_nav_cmd: ids up to this are nav commands
# EKF_STATUS_REPORT flags: attitude, velocities, positions (rel/abs), predicted positions; before the
# GPS: attitude, velocities, vertical position, constant-position mode (SITL's 831 and 167)
_EKF_READY, _EKF_WAITING = 831, 167
MISSION_STATE_NO_MISSION, MISSION_STATE_NOT_STARTED, MISSION_STATE_ACTIVE = 1, 2, 3
MISSION_STATE_PAUSED, MISSION_STATE_COMPLETE = 4, 5


def _system_status(r) -> int:
    if r.battery_empty:
        return MAV_STATE_CRITICAL
    if not r.personality.system_status_by_mode:
        return MAV_STATE_ACTIVE if r.armed else MAV_STATE_STANDBY
    # GCS_MAVLINK_Rover::vehicle_system_status: CALIBRATING while booting, STANDBY in HOLD, else ACTIVE
    if r.mode == md.INITIALISING:
        return MAV_STATE_CALIBRATING
    return MAV_STATE_STANDBY if r.mode == md.HOLD else MAV_STATE_ACTIVE


def _heartbeat(r):
    p = r.personality
    return r.mav.heartbeat_encode(MAV_TYPE_GROUND_ROVER, p.autopilot_id, p.base_mode(r.mode, r.armed),
                                  p.custom_mode(r.mode), _system_status(r))


def _ekf_status_report(r):
    if not r.personality.sends_ekf_status:
        return None
    return r.mav.ekf_status_report_encode(_EKF_READY if r.ready else _EKF_WAITING, 0.01, 0.006, 0.01, 0.03, 0.0)


def _nav_controller_output(r):
    """Only in the autopilot modes, as Rover sends it."""
    if r.mode not in (md.AUTO, md.GUIDED, md.RTL, md.SMART_RTL, md.LOITER):
        return None
    target = r.nav.target() if r.mode == md.AUTO else (
        r.guided_target if r.mode == md.GUIDED else (float(r.home[0]), float(r.home[1])))
    dist_m, bearing = 0.0, r.kin.heading_deg
    if target is not None:
        north, east = geo.offset_ne_m(r.kin.lat_e7, r.kin.lon_e7, target[0], target[1])
        dist_m, bearing = math.hypot(north, east), math.degrees(math.atan2(east, north))
    return r.mav.nav_controller_output_encode(0.0, 0.0, int(round(r.kin.heading_deg)), int(round(bearing)),
                                              min(int(dist_m), 0xFFFF), 0.0, 0.0, 0.0)


def _attitude(r):
    yaw = math.radians(((r.kin.heading_deg + 180.0) % 360.0) - 180.0)
    return r.mav.attitude_encode(r.time_boot_ms(), 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def _local_position_ned(r):
    north, east = geo.offset_ne_m(r.home[0], r.home[1], r.kin.lat_e7, r.kin.lon_e7)
    return r.mav.local_position_ned_encode(r.time_boot_ms(), north, east, -(r.kin.alt_m - r.home[2]),
                                           r.kin.vn_m_s, r.kin.ve_m_s, 0.0)


def _global_position_int(r):
    return r.mav.global_position_int_encode(
        r.time_boot_ms(), int(round(r.kin.lat_e7)), int(round(r.kin.lon_e7)), int(r.kin.alt_m * 1000),
        int((r.kin.alt_m - r.home[2]) * 1000), int(r.kin.vn_m_s * 100), int(r.kin.ve_m_s * 100), 0,
        int(r.kin.heading_deg * 100) % 36000)


def mission_current(r):
    count = len(r.mission.items)
    first = r.nav.first_index
    total = max(count - first, 0) if count > first else 0xFFFF
    seq = r.nav.nav_index if r.nav.nav_index is not None else 0
    if r.personality.current_skips_do_commands:
        # AP_Mission::set_current_cmd to a do-command makes the next nav command current
        items = r.mission.items
        while first <= seq < count - 1 and items[seq].command > _MAV_CMD_NAV_LAST:
            seq += 1
    return r.mav.mission_current_encode(seq, total, mission_state(r), 1 if r.mode == md.AUTO else 0)


def mission_state(r) -> int:
    """MISSION_CURRENT's mission_state: no mission, not started, active, paused or complete."""
    if len(r.mission.items) <= r.nav.first_index:
        return MISSION_STATE_NO_MISSION
    state = r.nav.state
    if state == RUNNING:
        return MISSION_STATE_ACTIVE
    if state == COMPLETE:
        return MISSION_STATE_COMPLETE
    if state == STOPPED:
        return MISSION_STATE_PAUSED
    return MISSION_STATE_NOT_STARTED


def _home_position(r):
    """Rover 4.7 sends its home with q = NaN; none before the EKF has a position."""
    if not r.ready:
        return None
    lat, lon, alt = r.home
    q = list(r.personality.home_quaternion)
    return r.mav.home_position_encode(int(lat), int(lon), int(alt * 1000), 0.0, 0.0, 0.0,
                                      q, 0.0, 0.0, 0.0, int(r.sim_s * 1e6))


def _autopilot_version(r):
    major, minor, patch, kind = r.personality.sw_version
    version = (major << 24) | (minor << 16) | (patch << 8) | kind
    uid = 0x4D4F434B00000000 | r.spec.sysid  # "MOCK" + sysid
    return r.mav.autopilot_version_encode(_CAPABILITIES, version, 0, 0, 0, b"mock\0\0\0\0", b"\0" * 8,
                                          b"\0" * 8, 0x1209, r.personality.usb_product_id,
                                          uid, [0] * 18)


BUILDERS = {0: _heartbeat, 1: sensors.sys_status, 24: sensors.gps_raw_int, 30: _attitude, 32: _local_position_ned,
             33: _global_position_int, 42: mission_current, 62: _nav_controller_output,
             147: sensors.battery_status, 148: _autopilot_version, 193: _ekf_status_report, 242: _home_position}
