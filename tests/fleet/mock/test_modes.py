"""Modes on the wire: SET_MODE and DO_SET_MODE, and the heartbeat's custom mode that follows.

Each flavour's mode numbers: tests/fleet/mock/test_flavours.py and tests/fleet/mock/flavours/."""

from __future__ import annotations

from fleet.mock import modes as md


def test_the_internal_modes_are_distinct_names():
    names = [md.MANUAL, md.ACRO, md.STEERING, md.HOLD, md.LOITER, md.AUTO, md.RTL, md.SMART_RTL, md.GUIDED,
             md.INITIALISING]
    assert len(set(names)) == len(names) and md.NEEDS_POSITION < set(names)
    assert md.MANUAL not in md.NEEDS_POSITION and md.AUTO in md.NEEDS_POSITION


def test_set_mode_message_and_command(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.set_mode_send(1, 1, 0)                                     # SET_MODE MANUAL
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 0, sysid=1) is not None
    assert g.command(1, 176, 1, 4).result == 0                       # DO_SET_MODE HOLD
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 4, sysid=1) is not None

