"""Telemetry streams on the wire: 1 Hz until asked, REQUEST_DATA_STREAM and SET_MESSAGE_INTERVAL."""

from __future__ import annotations

import time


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
