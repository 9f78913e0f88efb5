"""Fence and rally points: encoding, upload and read-back on the mock rover. `mtusp upload` with a
keep-out plan, and a rover driven at the fence stopped by the (mock) autopilot: tests/app/test_fence.py.

Against ArduPilot SITL: tests/sitl/test_fence_sitl.py.
"""

from __future__ import annotations

import os
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.errors import MissionError  # noqa: E402
from mission_io.fence import (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, FenceAction, apply_fence,  # noqa: E402
                              download_items, fence_items, rally_items, upload_items)
from mission_io.geodesy import GeoFrame  # noqa: E402
from mission_io.items import RawItem  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.params import VehicleParams  # noqa: E402
from mtusp.zones import KeepOut, Zone, ZoneKind  # noqa: E402

FRAME = GeoFrame(47.0, 8.0, 0.0)
HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
BOX = Zone(ZoneKind.EXCLUSION, ((40.0, -10.0), (60.0, -10.0), (60.0, 10.0), (40.0, 10.0)))
BOUNDARY = Zone(ZoneKind.INCLUSION, centre_m=(0.0, 0.0), radius_m=200.0)
KEEP_OUT = KeepOut((BOX, BOUNDARY))
FAST = dict(timeout_s=0.3, retries=3)


def test_fence_items_follow_ardupilots_encoding():
    items = fence_items(KEEP_OUT, FRAME)
    assert [i.command for i in items] == [5002] * 4 + [5003]
    assert [i.param1 for i in items] == [4.0] * 4 + [200.0]
    assert [i.seq for i in items] == list(range(5))
    assert all(i.mission_type == MISSION_TYPE_FENCE and i.frame == 0 for i in items)
    lat, lon, _ = FRAME.to_wgs84(60.0, 10.0)
    assert (items[2].x, items[2].y) == (round(lat * 1e7), round(lon * 1e7))
    (rally,) = rally_items([(1.0, 2.0)], FRAME)
    assert rally.command == 5100 and rally.frame == 6 and rally.mission_type == MISSION_TYPE_RALLY


@pytest.fixture
def rover():
    with MockFleet.spawn([RoverSpec(sysid=1, time_scale=5.0, speed_m_s=2.0, **HOME)]) as f:
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            yield f, link


def test_apply_fence_uploads_reads_back_and_enables(rover):
    _, link = rover
    result = apply_fence(link, 1, KEEP_OUT, [(0.0, 0.0)], FRAME, FenceAction.HOLD, vehicle="ugv1", **FAST)
    assert (result.fence_items, result.rally_items) == (5, 1)
    assert result.params == {"FENCE_TYPE": 4.0, "FENCE_ACTION": 2.0, "FENCE_ENABLE": 1.0}
    got = download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST)
    assert [(i.command, i.param1, i.x, i.y) for i in got] == \
           [(i.command, i.param1, i.x, i.y) for i in fence_items(KEEP_OUT, FRAME)]
    (rally,) = download_items(link, 1, MISSION_TYPE_RALLY, vehicle="ugv1", **FAST)
    assert rally.frame == 3 and rally.command == 5100        # read back as MAV_FRAME_GLOBAL_RELATIVE_ALT
    params = VehicleParams(link, 1, **FAST)
    assert params.get("FENCE_ENABLE") == 1 and params.get("FENCE_ACTION") == 2
    assert "fence of 5 items and 1 rally point(s)" in result.summary()
    # what it changed, from the mock's Rover defaults (FENCE_ENABLE 0, FENCE_TYPE 6, FENCE_ACTION 1)
    assert {c.name: (c.old, c.new) for c in result.changes} == {
        "FENCE_ENABLE": (0.0, 1.0), "FENCE_TYPE": (6.0, 4.0), "FENCE_ACTION": (1.0, 2.0)}
    again = apply_fence(link, 1, KEEP_OUT, [(0.0, 0.0)], FRAME, FenceAction.HOLD, vehicle="ugv1", **FAST)
    assert again.changes == ()                                 # already so: nothing changed


def test_a_fence_the_autopilot_refuses_is_an_error_naming_it(rover):
    _, link = rover
    bad = (RawItem(0, 0, 5002, param1=2.0, x=470000000, y=80000000, mission_type=1),)   # 2-vertex polygon
    with pytest.raises(MissionError, match="fence upload.*MAV_MISSION_INVALID_PARAM1"):
        upload_items(link, 1, bad, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST)
    assert download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST) == []
    upload_items(link, 1, fence_items(KEEP_OUT, FRAME), MISSION_TYPE_FENCE, vehicle="ugv1", **FAST)
    upload_items(link, 1, (), MISSION_TYPE_FENCE, vehicle="ugv1", **FAST)     # an empty upload clears
    assert download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST) == []


class Watch:
    """Positions (map metres) and modes of one rover, from its own telemetry (tests/app/test_fence.py and
    tests/sitl/test_fence_sitl.py watch with it)."""

    def __init__(self, link: MavLink, sysid: int, frame: GeoFrame = FRAME) -> None:
        self.frame = frame
        self.track: list[tuple[float, float]] = []
        self.modes: list[int] = []
        self.texts: list[str] = []
        self.cond = threading.Condition()
        link.subscribe(sysid, self._on)

    def _on(self, msg) -> None:
        kind = msg.get_type()
        with self.cond:
            if kind == "GLOBAL_POSITION_INT":
                self.track.append(self.frame.from_wgs84(msg.lat / 1e7, msg.lon / 1e7))
            elif kind == "HEARTBEAT" and msg.autopilot != 0:
                self.modes.append(msg.custom_mode)
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace"))
            self.cond.notify_all()

    def wait(self, pred, timeout_s: float) -> bool:
        with self.cond:
            return self.cond.wait_for(pred, timeout_s)
