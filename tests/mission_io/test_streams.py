"""mission_io.streams: asking a vehicle for its telemetry at a rate (the mock rover obeys as ArduPilot does)."""

from __future__ import annotations

import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.errors import MissionInputError  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates  # noqa: E402


def test_positions_come_at_the_rate_asked_for():
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            times, enough = [], threading.Event()

            def on_msg(msg) -> None:
                if msg.get_type() == "GLOBAL_POSITION_INT":
                    times.append(time.monotonic())
                    if len(times) >= 12:
                        enough.set()

            link.subscribe(1, on_msg)
            request_rates(link, 1, {MSG_GLOBAL_POSITION_INT: 10.0})
            assert enough.wait(10.0)
            gaps = sorted(b - a for a, b in zip(times[-8:], times[-7:]))
            assert gaps[len(gaps) // 2] < 0.5  # about 10 Hz (the median: a loaded machine stalls now and then)


def test_a_bad_rate_is_refused():
    with pytest.raises(MissionInputError, match="rate -1 Hz for message 33"):
        request_rates(None, 1, {MSG_GLOBAL_POSITION_INT: -1})
