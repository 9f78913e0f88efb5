"""The mock rover's ArduPilot flavour and ArduPilot Rover 4.7 SITL, one test body for both.

Each test runs on ``vehicle`` = mock and = sitl (skipped where no SITL is found). Times the
vehicle keeps (re-requests, the upload timeout, stream rates) are in the vehicle's own
seconds: SITL runs at SPEEDUP x the wall clock, the mock's protocol on the wall clock.
"""

from __future__ import annotations

import math
import statistics
import time

ACCEPTED, FAILED = 0, 4
MISSION_ACCEPTED, INVALID_SEQUENCE, CANCELLED = 0, 13, 15
POSITION_STREAM = 6
RESTARTED = "Auto mission changed, restarted command"


def _renumber(gcs, items: list) -> list:
    """The same items with seq = their index (after inserting a do-command)."""
    return [gcs.mav.mission_item_int_encode(m.target_system, m.target_component, i, m.frame, m.command, m.current,
                                            m.autocontinue, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z,
                                            0) for i, m in enumerate(items)]


def _with_speed(gcs, home, n: int, **kw) -> list:
    items = gcs.waypoints(home, n, **kw)
    items.insert(2, gcs.item(2, 0.0, 0.0, frame=2, command=178, params=(1.0, 1.5, -1.0, 0.0)))
    return _renumber(gcs, items)


def test_upload_read_back_clear_and_count_zero(vehicle, gcs):
    items = _with_speed(gcs, vehicle.home, 5)
    result, requests = gcs.upload(items)
    assert result == MISSION_ACCEPTED
    assert {r.get_type() for r in requests} == {"MISSION_REQUEST"}   # the deprecated float request
    assert [r.seq for r in requests] == list(range(len(items)))
    back = gcs.download()
    assert [(m.seq, m.frame, m.command, m.current) for m in back] == [
        (0, 0, 16, 0), (1, 3, 16, 0), (2, 0, 178, 0), (3, 3, 16, 0), (4, 3, 16, 0), (5, 3, 16, 0)]
    assert [(m.x, m.y) for m in back[3:]] == [(m.x, m.y) for m in items[3:]]      # integer read-back exact
    assert (back[2].param1, back[2].param2, back[2].param3) == (1.0, 1.5, -1.0)
    assert "Flight plan received" in gcs.texts() + [m.text for m in gcs.collect("STATUSTEXT", 0.5)]
    assert gcs.clear() == MISSION_ACCEPTED and gcs.count() == 0        # not 1: no home either
    assert gcs.upload(items)[0] == MISSION_ACCEPTED and gcs.count() == len(items)
    assert gcs.upload([])[0] == MISSION_ACCEPTED and gcs.count() == 0  # a count-0 upload clears too


def test_wrong_seq_is_invalid_sequence_then_requested_again(vehicle, gcs):
    items = gcs.waypoints(vehicle.home, 4)
    gcs.mav.mission_count_send(1, 1, len(items), 0)
    requests, acks, wrong_sent = [], [], False
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and (not acks or acks[-1] == INVALID_SEQUENCE):
        msg = gcs.recv(("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"), 3)
        if msg is None:
            break
        if msg.get_type() == "MISSION_ACK":
            acks.append(msg.type)
            continue
        requests.append(msg.seq)
        if msg.seq == 2 and not wrong_sent:
            wrong_sent = True
            gcs.mav.send(items[3])              # not what was asked for
        else:
            gcs.mav.send(items[msg.seq])
    assert acks == [INVALID_SEQUENCE, MISSION_ACCEPTED]
    assert requests == [0, 1, 2, 2, 3]             # item 2 asked for again (after ~1 s), then on
    assert [m.x for m in gcs.download()[1:]] == [m.x for m in items[1:]]


def test_abandoned_upload_leaves_a_mixed_mission(vehicle, gcs):
    old = gcs.waypoints(vehicle.home, 4, north_m=5.0)
    assert gcs.upload(old)[0] == MISSION_ACCEPTED
    new = gcs.waypoints(vehicle.home, 6, north_m=-5.0)
    gcs.mav.mission_count_send(1, 1, len(new), 0)
    for _ in range(3):                             # items 0..2, then silence
        req = gcs.recv(("MISSION_REQUEST", "MISSION_REQUEST_INT"), 3)
        gcs.mav.send(new[req.seq])
    silent = time.monotonic()
    mark = gcs.mark()
    again, ack = [], None
    while ack is None and time.monotonic() - silent < vehicle.wall_s(12) + 2:
        msg = gcs.recv(("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"), 0.5)
        if msg is None:
            continue
        t_vehicle = (time.monotonic() - silent) * vehicle.protocol_scale
        if msg.get_type() == "MISSION_ACK":
            ack = (msg.type, t_vehicle)
        else:
            again.append((msg.seq, t_vehicle))
    assert ack is not None and ack[0] == CANCELLED and 7.0 < ack[1] < 10.0, ack     # ~8 s after the last item
    assert {seq for seq, _ in again} == {3} and len(again) >= 5, again            # the missing item, ~1/s
    gaps = [b - a for (_, a), (_, b) in zip(again, again[1:])]
    assert all(0.5 < gap < 1.6 for gap in gaps), gaps
    texts = gcs.texts(mark) + [m.text for m in gcs.collect("STATUSTEXT", vehicle.wall_s(1.0))]
    assert "Mission upload timeout" in texts
    back = gcs.download()
    # items 1-2 overwritten by the new upload, item 3 still the old one: a mixed mission
    assert [m.x for m in back[1:]] == [new[1].x, new[2].x, old[3].x]


def test_set_current_to_a_do_item_reports_the_next_nav_item(vehicle, gcs):
    items = _with_speed(gcs, vehicle.home, 5)
    assert gcs.upload(items)[0] == MISSION_ACCEPTED
    assert gcs.result(224, 2) == ACCEPTED                     # the DO_CHANGE_SPEED at seq 2
    current = gcs.recv("MISSION_CURRENT", vehicle.wall_s(3) + 1, cond=lambda m: m.seq != 0)
    assert current.seq == 3 and current.total == len(items) - 1 and current.mission_state == 2  # NOT_STARTED


def test_set_current_survives_a_new_upload_of_the_same_length(vehicle, gcs):
    assert gcs.upload(gcs.waypoints(vehicle.home, 6, north_m=4.0))[0] == MISSION_ACCEPTED
    assert gcs.result(224, 4) == ACCEPTED
    assert gcs.upload(gcs.waypoints(vehicle.home, 6, north_m=3.0))[0] == MISSION_ACCEPTED
    assert gcs.recv("MISSION_CURRENT", vehicle.wall_s(3) + 1).seq == 4
    assert gcs.set_mode(4) == ACCEPTED and gcs.result(400, 1) == ACCEPTED
    mark = gcs.mark()
    assert gcs.result(300, 0, 0) == ACCEPTED                 # MISSION_START from HOLD: mode AUTO
    first = gcs.recv("STATUSTEXT", 3, cond=lambda m: m.text.startswith("Mission: "))
    assert first is not None, gcs.texts(mark)
    assert first.text == "Mission: 4 WP"


def test_parameters_by_name(vehicle, gcs):
    sysid = gcs.param("MAV_SYSID")
    assert (sysid.param_value, sysid.param_type, sysid.param_index) == (1.0, 4, 65535)   # INT16, by name
    assert gcs.param("MAV_GCS_SYSID").param_value == 255.0
    assert gcs.param("SYSID_THISMAV", timeout=1.0) is None             # gone in 4.7: no reply at all
    old = gcs.param("WP_RADIUS").param_value
    try:
        echo = gcs.set_param("WP_RADIUS", 2.5)
        assert (echo.param_value, echo.param_index) == (2.5, 65535)
        assert gcs.param("WP_RADIUS").param_value == 2.5
    finally:
        gcs.set_param("WP_RADIUS", old)


def test_heartbeat_modes_texts_and_no_such_mode(vehicle, gcs):
    hb = gcs.heartbeat_in(0)
    assert (hb.base_mode, hb.system_status) == (65, 4)          # MANUAL, disarmed: ACTIVE
    for mode, base, status in ((4, 1, 3), (15, 9, 4), (1, 65, 4), (5, 9, 4), (4, 1, 3)):
        assert gcs.set_mode(mode) == ACCEPTED, mode
        hb = gcs.heartbeat_in(mode)
        assert (hb.base_mode, hb.system_status) == (base, status), mode
    mark = gcs.mark()
    assert gcs.result(400, 1) == ACCEPTED
    hb = gcs.recv("HEARTBEAT", 3, cond=lambda m: m.base_mode & 128)
    assert (hb.custom_mode, hb.base_mode, hb.system_status) == (4, 129, 3)   # armed in HOLD: STANDBY
    assert gcs.result(400, 1) == ACCEPTED                                     # again: fine, no text
    assert gcs.result(400, 0) == ACCEPTED and gcs.result(400, 0) == ACCEPTED
    assert gcs.set_mode(99) == FAILED
    gcs.collect("STATUSTEXT", vehicle.wall_s(1.0))
    texts = gcs.texts(mark)
    assert texts.count("Throttle armed") == 1 and texts.count("Throttle disarmed") == 1, texts
    assert "No such mode 99" in texts


def test_do_change_speed_only_in_auto_and_wp_speed_unchanged(vehicle, gcs):
    wp_speed = gcs.param("WP_SPEED").param_value
    assert gcs.set_mode(4) == ACCEPTED
    assert gcs.result(178, 1, 1.5, -1) == FAILED                      # HOLD: refused
    assert gcs.upload(gcs.waypoints(vehicle.home, 4, north_m=40.0))[0] == MISSION_ACCEPTED
    assert gcs.result(400, 1) == ACCEPTED and gcs.set_mode(10) == ACCEPTED
    assert gcs.result(178, 1, 1.5, -1) == ACCEPTED                    # AUTO: the mode's speed
    assert gcs.result(178, 1, -2.0, -1) == FAILED
    assert gcs.param("WP_SPEED").param_value == wp_speed              # not the parameter


def test_mission_current_on_its_stream_tick_while_driving(vehicle, gcs):
    gcs.mav.request_data_stream_send(1, 1, POSITION_STREAM, 1, 1)
    assert gcs.upload(gcs.waypoints(vehicle.home, 3, north_m=30.0))[0] == MISSION_ACCEPTED
    assert gcs.result(400, 1) == ACCEPTED and gcs.set_mode(10) == ACCEPTED
    current = gcs.recv("MISSION_CURRENT", vehicle.wall_s(3) + 1, cond=lambda m: m.seq == 1)
    assert current is not None and current.mission_state == 3 and current.mission_mode == 1   # ACTIVE, AUTO
    # 1 Hz, not on each change: judged on the median gap and the mean over four, since one message
    # our process reads late (a loaded machine) makes one gap short and the next long
    ticks = [time.monotonic() for _ in range(5) if gcs.recv("MISSION_CURRENT", vehicle.wall_s(2) + 1)]
    gaps = [(b - a) * vehicle.protocol_scale for a, b in zip(ticks, ticks[1:])]
    assert len(gaps) == 4, gaps
    assert 0.6 < statistics.median(gaps) < 1.5 and 0.75 < sum(gaps) / 4 < 1.3, gaps


def test_streams_1_hz_until_asked_then_request_data_stream(vehicle, gcs):
    gcs.drain()
    window = vehicle.wall_s(4.0)
    n = len(gcs.collect("GLOBAL_POSITION_INT", window))
    assert 3 <= n <= 6, n                                              # 1 Hz of the vehicle's time
    try:
        gcs.mav.request_data_stream_send(1, 1, POSITION_STREAM, 4, 1)
        # no answer to a stream request: the next command's is (one link, handled in order), so once
        # GET_MESSAGE_INTERVAL is acknowledged the 4 Hz is in effect; what the 1 Hz sent before is drained
        assert gcs.result(510, 33) == ACCEPTED
        gcs.drain()
        n = len(gcs.collect("GLOBAL_POSITION_INT", window))
        assert 12 <= n <= 20, n                                        # 4 Hz
        assert gcs.result(511, 33, 0) == ACCEPTED                      # interval 0: back to the stream's 4 Hz
        n = len(gcs.collect("GLOBAL_POSITION_INT", window))
        assert 12 <= n <= 20, n
    finally:
        gcs.mav.request_data_stream_send(1, 1, POSITION_STREAM, 1, 1)


def test_autopilot_version_and_home_set_where_armed(vehicle, gcs):
    gcs.mav.command_long_send(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
    version = gcs.recv("AUTOPILOT_VERSION", 3)
    assert version.flight_sw_version >> 16 == 0x0407                 # 4.7
    basics = 1 | 2 | 4 | 8 | 8192                                      # MISSION_FLOAT, PARAM_FLOAT, MISSION_INT, COMMAND_INT, MAVLINK2
    assert version.capabilities & basics == basics
    assert gcs.set_mode(4) == ACCEPTED and gcs.result(400, 1) == ACCEPTED   # arming sets home here
    here = gcs.recv("GLOBAL_POSITION_INT", vehicle.wall_s(2) + 1)
    gcs.mav.command_long_send(1, 1, 512, 0, 242, 0, 0, 0, 0, 0, 0)
    home = gcs.recv("HOME_POSITION", 3)
    north_m = (home.latitude - here.lat) * 1e-7 * 111_195
    east_m = (home.longitude - here.lon) * 1e-7 * 111_195 * math.cos(math.radians(vehicle.home[0]))
    assert math.hypot(north_m, east_m) < 1.0, (north_m, east_m)
    assert all(math.isnan(q) for q in home.q)


def test_upload_while_driving_in_auto_restarts_the_command_for_each_item(vehicle, gcs):
    items = gcs.waypoints(vehicle.home, 12, north_m=20.0)
    assert gcs.upload(items)[0] == MISSION_ACCEPTED
    assert gcs.result(400, 1) == ACCEPTED and gcs.set_mode(10) == ACCEPTED
    assert gcs.recv("STATUSTEXT", 3, cond=lambda m: m.text == "Mission: 1 WP") is not None
    mark = gcs.mark()
    assert gcs.upload(gcs.waypoints(vehicle.home, 12, north_m=19.0))[0] == MISSION_ACCEPTED
    gcs.collect("STATUSTEXT", vehicle.wall_s(1.0))
    restarted = gcs.texts(mark).count(RESTARTED)
    assert len(items) - 2 <= restarted <= len(items) + 3, gcs.texts(mark)


def test_a_float_mission_request_download_is_answered_with_a_warning(vehicle, gcs):
    assert gcs.upload(gcs.waypoints(vehicle.home, 3))[0] == MISSION_ACCEPTED
    mark = gcs.mark()
    gcs.mav.mission_request_send(1, 1, 1, 0)
    item = gcs.recv("MISSION_ITEM", 3)                     # answered in kind: float degrees
    assert item.seq == 1 and abs(item.x - vehicle.home[0]) < 1e-3
    gcs.collect("STATUSTEXT", vehicle.wall_s(1.0))
    assert "got MISSION_REQUEST; use MISSION_REQUEST_INT!" in gcs.texts(mark)


def test_set_current_past_the_end_of_a_shorter_new_upload(vehicle, gcs):
    assert gcs.upload(gcs.waypoints(vehicle.home, 6, north_m=4.0))[0] == MISSION_ACCEPTED
    assert gcs.result(224, 5) == ACCEPTED
    assert gcs.upload(gcs.waypoints(vehicle.home, 4, north_m=3.0))[0] == MISSION_ACCEPTED
    assert gcs.set_mode(4) == ACCEPTED and gcs.result(400, 1) == ACCEPTED
    mark = gcs.mark()
    assert gcs.result(300, 0, 0) == ACCEPTED
    first = gcs.recv("STATUSTEXT", 3, cond=lambda m: m.text.startswith("Mission"))
    assert first is not None, gcs.texts(mark)
    assert first.text == "Mission: 1 WP"                     # the stale current item is forgotten


def test_do_pause_continue_is_unsupported_and_hold_then_auto_resumes_the_same_item(vehicle, gcs):
    # Rover 4.7 has no MAV_CMD_DO_PAUSE_CONTINUE (Copter and Plane do): UNSUPPORTED in every mode,
    # the rover drives on. A live hold is mode HOLD; mode AUTO then continues at the current item.
    unsupported = 3
    assert gcs.result(193, 0) == unsupported                           # MANUAL
    assert gcs.upload(gcs.waypoints(vehicle.home, 4, north_m=40.0))[0] == MISSION_ACCEPTED
    assert gcs.result(400, 1) == ACCEPTED and gcs.set_mode(10) == ACCEPTED
    gcs.mav.request_data_stream_send(1, 1, POSITION_STREAM, 4, 1)
    assert gcs.recv("GLOBAL_POSITION_INT", vehicle.wall_s(5) + 1, cond=lambda m: math.hypot(m.vx, m.vy) > 100)
    assert gcs.result(193, 0) == unsupported                           # AUTO, driving: not paused
    moving = gcs.recv("GLOBAL_POSITION_INT", vehicle.wall_s(1) + 1)
    assert math.hypot(moving.vx, moving.vy) > 100
    seq = gcs.recv("MISSION_CURRENT", vehicle.wall_s(2) + 1).seq
    assert gcs.set_mode(4) == ACCEPTED
    stopped = gcs.recv("GLOBAL_POSITION_INT", vehicle.wall_s(8) + 1, cond=lambda m: math.hypot(m.vx, m.vy) < 5)
    assert stopped is not None
    assert gcs.set_mode(10) == ACCEPTED
    assert gcs.recv("GLOBAL_POSITION_INT", vehicle.wall_s(5) + 1, cond=lambda m: math.hypot(m.vx, m.vy) > 100)
    assert gcs.recv("MISSION_CURRENT", vehicle.wall_s(2) + 1).seq == seq   # not restarted from item 1
    gcs.mav.request_data_stream_send(1, 1, POSITION_STREAM, 1, 1)
