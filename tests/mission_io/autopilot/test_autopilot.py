"""mission_io.autopilot: the lookup, and each flavour's modes and start as the mock rover takes them.

The mock (fleet/mock) keeps its own mode tables and shares no code with mission_io: a mode number
or a start sequence wrong here is refused there or leaves the rover in another mode.
"""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.autopilot import AUTOPILOTS, Autopilot, Mode, autopilot_for, autopilot_of_heartbeat, set_mode  # noqa: E402
from mission_io.errors import MissionInputError  # noqa: E402
from mission_io.flavour import Flavour  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.protocol import _steps, upload_mission  # noqa: E402

FAST = dict(timeout_s=0.5, retries=3)


def test_every_flavour_has_its_autopilot_and_an_unknown_one_is_one_line():
    assert set(AUTOPILOTS) == set(Flavour)
    for flavour in Flavour:
        autopilot = autopilot_for(flavour.value)
        assert isinstance(autopilot, Autopilot) and autopilot.flavour is flavour
        assert autopilot_of_heartbeat(autopilot.heartbeat_autopilot) is autopilot
    assert autopilot_of_heartbeat(0) is None  # MAV_AUTOPILOT_GENERIC: none of ours
    with pytest.raises(MissionInputError, match="^flavour 'px5' is not one of ardupilot, px4$"):
        autopilot_for("px5")


@pytest.mark.parametrize("flavour", list(Flavour))
def test_the_heartbeat_names_the_flavour_and_each_mode_is_taken(flavour, until):
    autopilot = autopilot_for(flavour)
    spec = RoverSpec(sysid=3, flavour=flavour.value, home_lat_deg=47.0, home_lon_deg=8.0)
    with MockFleet.spawn([spec]) as fleet, MavLink(fleet.rovers[0].url) as link:
        hb = link.wait_heartbeat(3, timeout=5.0)
        assert hb.flavour is flavour and autopilot_of_heartbeat(hb.autopilot) is autopilot
        wps = [Waypoint(47.0 + 2e-4 * i, 8.0) for i in range(3)]
        upload_mission(link, 3, Mission.from_waypoints("ugv3", wps, flavour), **FAST)
        _steps(link, 3, hb.compid, "ugv3", autopilot.start_steps(1), **FAST)
        assert until(lambda: link.heartbeat(3).armed and autopilot.in_mode(link.heartbeat(3).custom_mode, Mode.AUTO))
        for mode in (Mode.HOLD, Mode.RTL, Mode.AUTO):
            _steps(link, 3, hb.compid, "ugv3", (set_mode(autopilot, mode),), **FAST)
            assert until(lambda: autopilot.in_mode(link.heartbeat(3).custom_mode, mode)), mode
            others = [m for m in Mode if m is not mode]
            assert not any(autopilot.in_mode(link.heartbeat(3).custom_mode, m) for m in others)
