"""Sending a rover home and leaving it safe (mission_io.endings) on the mock rover, each step acknowledged."""

from __future__ import annotations

import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.endings import OnEnd, end_vehicle, return_home  # noqa: E402
from mission_io.errors import MissionError  # noqa: E402
from mission_io.link import MavLink  # noqa: E402


def _mode_becomes(link, mode: int, armed: bool | None = None, timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        hb = link.heartbeat(1)
        if hb is not None and hb.custom_mode == mode and (armed is None or hb.armed == armed):
            return True
        time.sleep(0.05)
    return False


def test_rtl_hold_and_disarm_are_acknowledged_and_taken():
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0)]) as f:
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            from mission_io.protocol import _command
            _command(link, 1, 1, "ugv1", "arm", 400, (1.0,), 0.5, 3)
            return_home(link, 1, timeout_s=0.5, vehicle="ugv1")
            assert _mode_becomes(link, 11)
            end_vehicle(link, 1, OnEnd.HOLD, timeout_s=0.5, vehicle="ugv1")
            assert _mode_becomes(link, 4, armed=True)
            end_vehicle(link, 1, "disarm", timeout_s=0.5, vehicle="ugv1")
            assert _mode_becomes(link, 4, armed=False)
            with pytest.raises(ValueError):
                end_vehicle(link, 1, "explode", timeout_s=0.5)


def test_a_refused_mode_names_the_step():
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0, ekf_ready_s=60.0)]) as f:
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            with pytest.raises(MissionError, match="set RTL"):     # no position yet: RTL is refused
                return_home(link, 1, timeout_s=0.3, retries=1, vehicle="ugv1")
