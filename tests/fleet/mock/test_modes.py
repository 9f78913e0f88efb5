"""Modes on the wire: SET_MODE and DO_SET_MODE, and the heartbeat's custom mode that follows."""

from __future__ import annotations


def test_set_mode_message_and_command(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.set_mode_send(1, 1, 0)                                     # SET_MODE MANUAL
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 0, sysid=1) is not None
    assert g.command(1, 176, 1, 4).result == 0                       # DO_SET_MODE HOLD
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 4, sysid=1) is not None
