"""Telemetry streams on the wire: 1 Hz until asked, REQUEST_DATA_STREAM and SET_MESSAGE_INTERVAL."""

from __future__ import annotations

import time

from fleet.mock.flavours import personality_of
from fleet.mock.streams import HEARTBEAT, MAV_DATA_STREAM_ALL, Streams


def test_streams_at_1_hz_until_asked_request_data_stream_and_message_interval(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.drain()
    assert 1 <= len(g.collect("GLOBAL_POSITION_INT", 2.0, sysid=1)) <= 3     # 1 Hz, as Rover 4.7 SITL (not faster)
    g.mav.request_data_stream_send(1, 1, 6, 10, 1)                           # POSITION at 10 Hz
    time.sleep(0.2)
    g.drain()
    assert len(g.collect("LOCAL_POSITION_NED", 2.0, sysid=1)) >= 8       # 10 Hz asked: far more than 1 Hz
    assert g.command(1, 511, 33, 500_000).result == 0                        # one message: 2 Hz
    g.mav.command_long_send(1, 1, 510, 0, 33, 0, 0, 0, 0, 0, 0)             # answered before its ACK
    assert g.recv("MESSAGE_INTERVAL", 2, sysid=1).interval_us == 500_000
    assert g.command(1, 511, 33, 0).result == 0                              # 0: the group's 10 Hz again
    g.mav.command_long_send(1, 1, 510, 0, 33, 0, 0, 0, 0, 0, 0)
    assert g.recv("MESSAGE_INTERVAL", 2, sysid=1).interval_us == 100_000
    g.mav.request_data_stream_send(1, 1, 6, 0, 0)                            # stop POSITION
    time.sleep(0.2)
    g.drain()
    assert g.collect("GLOBAL_POSITION_INT", 1.2, sysid=1) == []
    g.mav.request_data_stream_send(1, 1, 6, 1, 1)                            # back to 1 Hz


def test_rover_47_streams_every_group_at_1_hz_and_px4_positions_at_5():
    ap, px4 = Streams(personality_of("ardupilot"), 0.0), Streams(personality_of("px4"), 0.0)
    assert ap.interval_s(33) == 1.0 and ap.interval_s(HEARTBEAT) == 1.0
    assert px4.interval_s(33) == 0.2 and px4.interval_s(147) == 2.0
    assert ap.interval_s(148) is None            # AUTOPILOT_VERSION: on request only


def test_due_sends_what_is_due_and_says_when_next():
    s = Streams(personality_of("ardupilot"), 0.0)
    send, next_s = s.due(0.0, 1.0)
    assert set(send) == set(s.messages()) and next_s == 1.0
    assert s.due(0.5, 1.0)[0] == []
    send, _ = s.due(1.0, 4.0)                   # a mission upload in progress: streams 4x slower, not the heartbeat
    assert HEARTBEAT in send
    assert s.due(2.5, 4.0)[0] == [HEARTBEAT]


def test_message_interval_overrides_its_group_and_request_data_stream_sets_a_group():
    s = Streams(personality_of("ardupilot"), 0.0)
    s.set_interval(33, 100_000, 0.0)
    assert s.interval_s(33) == 0.1 and s.interval_s(32) == 1.0
    s.set_interval(33, -1, 0.0)
    assert s.interval_s(33) is None
    s.set_interval(33, 0, 0.0)                   # back to the group
    s.request_data_stream(6, 4.0, True, 0.0)
    assert s.interval_s(33) == 0.25 and s.interval_s(32) == 0.25
    s.request_data_stream(MAV_DATA_STREAM_ALL, 0.0, False, 0.0)
    assert all(s.interval_s(m) is None for m in (1, 24, 30, 32, 33, 147))
    px4 = Streams(personality_of("px4"), 0.0)
    px4.request_data_stream(6, 10.0, True, 0.0)  # PX4 ignores it
    assert px4.interval_s(33) == 0.2
