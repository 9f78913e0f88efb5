"""mission_io.exchanges: each protocol exchange run on its own against the mock rover over loopback."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.exchanges import Clear, Command, Download, Upload, enum_name  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402


@pytest.fixture(scope="module")
def link():
    with MockFleet.spawn([RoverSpec(sysid=1, flavour="px4", home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            yield link


def test_upload_then_download_then_clear(link):
    mission = Mission.from_waypoints("ugv1", [Waypoint(47.0 + 1e-5 * i, 8.0) for i in range(5)], "px4")
    steps = []
    up = Upload(link, 1, 1, mission.items, lambda step, done, total: steps.append((step, done, total)))
    assert up.run(0.3, 3) and up.error is None and up.max_requested == len(mission.items) - 1
    assert steps[-1] == ("upload", len(mission.items), len(mission.items))
    down = Download(link, 1, 1, None)
    assert down.run(0.3, 3) and [i.x for i in down.items] == [i.x for i in mission.items]
    clear = Clear(link, 1, 1)
    assert clear.run(0.3, 3) and clear.error is None
    empty = Download(link, 1, 1, None)
    assert empty.run(0.3, 3) and empty.items == []


def test_a_refused_command_carries_the_result_name(link):
    rtl_unarmed = Command(link, 1, 1, "set mode 99", 176, (1.0, 99.0, 99.0))  # no such PX4 mode
    assert rtl_unarmed.run(0.3, 2)
    assert rtl_unarmed.error is not None and rtl_unarmed.error.startswith("MAV_RESULT_")
    assert enum_name("MAV_RESULT", 4) == "MAV_RESULT_FAILED" and enum_name("MAV_RESULT", 999) == "MAV_RESULT 999"
