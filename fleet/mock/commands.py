"""What a rover does with each incoming MAVLink message.

Every COMMAND_LONG / COMMAND_INT is answered with a COMMAND_ACK (commands the
mock does not implement get ``MAV_RESULT_UNSUPPORTED``, as ArduPilot does).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from fleet.mock import items as it
from fleet.mock import modes as md
from fleet.mock import params
from fleet.mock.items import MissionItem
from fleet.mock.vehicle import (MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_FAILED,
                                MAV_RESULT_UNSUPPORTED, Rover)

log = logging.getLogger(__name__)

CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_DO_SET_MODE = 176
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_REPOSITION = 192
CMD_DO_SET_MISSION_CURRENT = 224
CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
CMD_GET_HOME_POSITION = 410
CMD_GET_MESSAGE_INTERVAL = 510
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
_FORCE_MAGIC = 21196


def handle(rover: Rover, msg, now_s: float) -> None:
    """Act on one message addressed to ``rover`` (the caller filtered by target system)."""
    kind = msg.get_type()
    mission_type = getattr(msg, "mission_type", 0)
    if rover.personality.has_fence_and_rally and mission_type in (1, 2):
        _mission_protocol(rover.fences, kind, msg, now_s, rover.fences.handle_clear_all)
        return
    if kind == "MISSION_CLEAR_ALL" and mission_type == 255:
        rover.fences.handle_clear_all(msg)
    if (kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and rover.personality.guided_by_mission_item
            and msg.current in (2, 3)
            and mission_type == 0):
        _guided_item(rover, msg)
        return
    if _mission_protocol(rover.mission, kind, msg, now_s, lambda m: rover.mission.handle_clear_all(m, rover.nav.running)):
        return
    if kind == "MISSION_SET_CURRENT":
        if rover.nav.set_current(msg.seq, rover.kin):
            rover.send_mission_current(force=True)
    elif kind == "REQUEST_DATA_STREAM":
        rover.streams.request_data_stream(msg.req_stream_id, msg.req_message_rate, bool(msg.start_stop), now_s)
    elif kind in ("COMMAND_LONG", "COMMAND_INT"):
        _command(rover, msg, now_s)
    elif kind == "SET_MODE":
        mode = rover.personality.mode_from_custom(msg.custom_mode, None)
        if mode is not None and msg.base_mode & md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            rover.set_mode(mode)
    elif kind == "TIMESYNC":
        if msg.tc1 == 0:
            reply = rover.mav.timesync_encode(int(now_s * 1e9), msg.ts1, msg.get_srcSystem(),
                                              msg.get_srcComponent())
            rover.send(reply)
    elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
        params.handle(rover, msg)
    elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
        if rover.mode == md.GUIDED and not (msg.type_mask & 0b111) == 0b111:
            rover.guided_target = (float(msg.lat_int), float(msg.lon_int))


def _mission_protocol(server, kind: str, msg, now_s: float, clear_all) -> bool:
    """A mission-protocol message to ``server``: the mission (:mod:`fleet.mock.mission`), or the fence (1)
    and rally points (2) (:mod:`fleet.mock.fence`); ``clear_all(msg)`` for MISSION_CLEAR_ALL. False for
    any other message."""
    if kind == "MISSION_COUNT":
        server.handle_count(msg, now_s)
    elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        server.handle_item(msg, now_s)
    elif kind == "MISSION_REQUEST_LIST":
        server.handle_request_list(msg)
    elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        server.handle_request(msg)
    elif kind == "MISSION_CLEAR_ALL":
        clear_all(msg)
    else:
        return False
    return True


def _guided_item(rover: Rover, msg) -> None:
    """ArduPilot's "guided mode waypoint": a mission item with current=2 (3: altitude change)."""
    item = MissionItem.from_msg(msg)
    result, stored = it.store_ardupilot(item)
    if result == it.MISSION_ACCEPTED and msg.current == 2:
        if rover.mode == md.GUIDED and it.is_location_command(item.command):
            rover.guided_target = (float(stored.x), float(stored.y))
        else:
            result = it.MISSION_ERROR
    rover.send(rover.mav.mission_ack_encode(msg.get_srcSystem(), msg.get_srcComponent(), result, 0))


def _num(value: float) -> float:
    """A parameter as a number: NaN (what MAVSDK sends for "unused") reads as 0."""
    return 0.0 if math.isnan(value) else float(value)


@dataclass(frozen=True)
class _Args:
    """A COMMAND_LONG / COMMAND_INT read: param1..4, x or lat deg, y or lon deg (NaN as 0), and when."""

    p: list[float]
    x: float
    y: float
    is_int: bool
    now_s: float


def _params(msg, now_s: float) -> _Args:
    """The arguments of a COMMAND_LONG / COMMAND_INT; NaN as 0."""
    p = [_num(v) for v in (msg.param1, msg.param2, msg.param3, msg.param4)]
    if msg.get_type() == "COMMAND_INT":
        return _Args(p, msg.x * 1e-7, msg.y * 1e-7, True, now_s)
    return _Args(p, _num(msg.param5), _num(msg.param6), False, now_s)


def _command(rover: Rover, msg, now_s: float) -> None:
    result = _execute(rover, msg, now_s)
    if result is None:
        return
    ack = rover.mav.command_ack_encode(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
    rover.send(ack)
    follow_up, rover.follow_up = rover.follow_up, []
    for msg_id in follow_up:
        rover.send_message(msg_id)


def _execute(rover: Rover, msg, now_s: float) -> int | None:
    """The result of one command (the handler of :data:`_HANDLERS`; UNSUPPORTED for any other)."""
    handler = _HANDLERS.get(msg.command)
    if handler is None:
        log.debug("sysid %d: command %d unsupported", rover.spec.sysid, msg.command)
        return MAV_RESULT_UNSUPPORTED
    return handler(rover, msg, _params(msg, now_s))


def _ok(done: bool) -> int:
    return MAV_RESULT_ACCEPTED if done else MAV_RESULT_FAILED


def _arm(rover: Rover, msg, a: _Args) -> int:
    return rover.arm(a.p[0] >= 0.5, force=int(a.p[1]) == _FORCE_MAGIC)


def _set_mode(rover: Rover, msg, a: _Args) -> int:
    if not int(a.p[0]) & md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return MAV_RESULT_UNSUPPORTED
    p = rover.personality
    sub = int(a.p[2]) if p.set_mode_sub_mode else None
    mode = p.mode_from_custom(int(a.p[1]), sub)
    if mode is None:
        if p.no_such_mode_text is not None:   # ArduPilot: Rover::set_mode -> notify_no_such_mode
            rover.statustext(4, p.no_such_mode_text.format(number=int(a.p[1])))
            return MAV_RESULT_FAILED
        return MAV_RESULT_UNSUPPORTED
    return _ok(rover.set_mode(mode))


def _mission_start(rover: Rover, msg, a: _Args) -> int:
    if rover.personality.mission_start_is_auto and not rover.spec.mission_start_restarts:
        # ArduPilot Rover: MISSION_START is "set mode AUTO" and nothing more. Entering AUTO
        # starts or resumes the mission (MIS_RESTART=0); already in AUTO it changes nothing,
        # not even after "Mission Complete" or a new upload.
        if rover.mode == md.AUTO and (not rover.nav.running or rover.mission_changed_since_start):
            log.warning("sysid %d: MISSION_START in AUTO does nothing on ArduPilot Rover (mission %s%s); "
                        "to (re)start: mode HOLD, MISSION_SET_CURRENT 1, mode AUTO", rover.spec.sysid,
                        rover.nav.state, ", new upload since it started" if rover.mission_changed_since_start
                        else "")
        return _ok(rover.set_mode(md.AUTO, reason="MISSION_START"))
    # PX4 (or mission_start_restarts): switch to AUTO (AUTO.MISSION) and run from param1.
    if not rover.set_mode(md.AUTO, reason="MISSION_START", resume=False):
        return MAV_RESULT_FAILED
    first = int(a.p[0])
    rover.nav.start(rover.kin, first if first > 0 else None)
    return MAV_RESULT_ACCEPTED


def _set_mission_current(rover: Rover, msg, a: _Args) -> int:
    if rover.nav.set_current(int(a.p[0]), rover.kin):
        rover.follow_up = [42]          # MISSION_CURRENT right after the ACK
        return MAV_RESULT_ACCEPTED
    return MAV_RESULT_DENIED


def _return_to_launch(rover: Rover, msg, a: _Args) -> int:
    return _ok(rover.set_mode(md.RTL))


def _change_speed(rover: Rover, msg, a: _Args) -> int:
    speed = a.p[1]
    if rover.personality.change_speed_in_auto_only:
        # Mode::set_desired_speed: the mode's speed, not WP_SPEED; refused outside AUTO (SITL 4.7:
        # FAILED in MANUAL, HOLD and GUIDED) and for a negative speed. A new mode starts at WP_SPEED.
        if rover.mode != md.AUTO or speed < 0:
            return MAV_RESULT_FAILED
        if speed > 0:
            rover.kin.speed_m_s = float(speed)
        return MAV_RESULT_ACCEPTED
    if speed > 0:
        rover.kin.speed_m_s = float(speed)
        return MAV_RESULT_ACCEPTED
    return MAV_RESULT_DENIED


def _set_home(rover: Rover, msg, a: _Args) -> int:
    if a.p[0] >= 0.5:
        rover.home = (int(round(rover.kin.lat_e7)), int(round(rover.kin.lon_e7)), rover.kin.alt_m)
    else:
        if not (-90 <= a.x <= 90 and -180 <= a.y <= 180):
            return MAV_RESULT_DENIED
        rover.home = (int(round(a.x * 1e7)), int(round(a.y * 1e7)), _num(msg.z if a.is_int else msg.param7))
    return MAV_RESULT_ACCEPTED


def _reposition(rover: Rover, msg, a: _Args) -> int:
    if not (-90 <= a.x <= 90 and -180 <= a.y <= 180) or (a.x == 0 and a.y == 0):
        return MAV_RESULT_DENIED
    if rover.mode != md.GUIDED and not rover.set_mode(md.GUIDED):
        return MAV_RESULT_FAILED
    if a.p[0] > 0:
        rover.kin.speed_m_s = float(a.p[0])
    rover.guided_target = (a.x * 1e7, a.y * 1e7)
    return MAV_RESULT_ACCEPTED


def _request_message(rover: Rover, msg, a: _Args) -> int:
    msg_id = {CMD_GET_HOME_POSITION: 242, CMD_REQUEST_AUTOPILOT_CAPABILITIES: 148}.get(msg.command, int(a.p[0]))
    if not rover.can_send(msg_id):
        return MAV_RESULT_FAILED
    rover.follow_up = [msg_id]  # sent right after the ACK, as ArduPilot does
    return MAV_RESULT_ACCEPTED


def _set_message_interval(rover: Rover, msg, a: _Args) -> int:
    return rover.set_interval(int(a.p[0]), a.p[1], a.now_s)


def _get_message_interval(rover: Rover, msg, a: _Args) -> int:
    msg_id = int(a.p[0])
    interval = rover.streams.interval_s(msg_id)
    interval_us = -1 if interval is None else int(round(interval * 1e6))
    rover.send(rover.mav.message_interval_encode(msg_id, interval_us))
    return MAV_RESULT_ACCEPTED


_HANDLERS = {
    CMD_COMPONENT_ARM_DISARM: _arm, CMD_DO_SET_MODE: _set_mode, CMD_MISSION_START: _mission_start,
    CMD_DO_SET_MISSION_CURRENT: _set_mission_current, CMD_NAV_RETURN_TO_LAUNCH: _return_to_launch,
    CMD_DO_CHANGE_SPEED: _change_speed, CMD_DO_SET_HOME: _set_home, CMD_DO_REPOSITION: _reposition,
    CMD_REQUEST_MESSAGE: _request_message, CMD_GET_HOME_POSITION: _request_message,
    CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_message, CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
}
