"""A mission that grows under a driving rover (what :mod:`fleet.window` relies on), on the mock
rover and on ArduPilot Rover 4.7 SITL alike.

- The first items go up and the rover starts on them; the whole mission then goes up while it
  drives in AUTO. ArduPilot stores it in place, so the rover drives every waypoint in order
  without a stop, and "Mission Complete" comes once, after the last one.
- A rover that finished its first items before the rest arrived holds at their end; started
  again from the first item it lacked (``start_mission(first_item=...)``), it drives the rest.
"""

from __future__ import annotations

import math
import threading
import time

from mission_io.items import Mission, Waypoint
from mission_io.link import MavLink
from mission_io.protocol import download_mission, start_mission, upload_mission

from tests.sitl.test_mission_io import STEP, _here

LEG_M = 10.0
WAYPOINTS = 9


def _zigzag(lat: float, lon: float) -> Mission:
    """Nine waypoints 10 m apart in a zigzag from where the rover stands."""
    dlat = LEG_M / 111_195.0
    dlon = LEG_M / (111_195.0 * math.cos(math.radians(lat)))
    pts = [(0, 0)] + [((k + 1) // 2, k // 2) for k in range(1, WAYPOINTS)]
    return Mission.from_waypoints("ugv1", [Waypoint(lat + a * dlat, lon + b * dlon) for a, b in pts], "ardupilot")


class Events:
    """MISSION_ITEM_REACHED and STATUSTEXT of one system, in order of arrival."""

    def __init__(self, link: MavLink, sysid: int) -> None:
        self.lock = threading.Lock()
        self.seen: list[tuple[str, object]] = []
        self.link = link
        self.handle = link.subscribe(sysid, self._on)

    def _on(self, msg) -> None:
        kind = msg.get_type()
        with self.lock:
            if kind == "MISSION_ITEM_REACHED":
                self.seen.append(("reached", int(msg.seq)))
            elif kind == "STATUSTEXT":
                text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
                self.seen.append(("text", text.rstrip("\x00")))

    def reached(self) -> list[int]:
        with self.lock:
            return [v for k, v in self.seen if k == "reached"]

    def wait(self, pred, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                if pred(list(self.seen)):
                    return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        self.link.unsubscribe(self.handle)


def _complete(seen) -> bool:
    return any(k == "text" and "Mission Complete" in v for k, v in seen)


def _distinct(seq: list[int]) -> list[int]:
    return [s for i, s in enumerate(seq) if i == 0 or s != seq[i - 1]]


def test_the_whole_mission_uploaded_while_the_rover_drives_its_first_items(vehicle):
    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        whole = _zigzag(*_here(link, vehicle.sysid))
        first = Mission(whole.vehicle_id, whole.flavour, whole.items[:4], whole.home)   # home and 3 waypoints
        events = Events(link, vehicle.sysid)
        try:
            upload_mission(link, vehicle.sysid, first, **STEP)
            start_mission(link, vehicle.sysid, **STEP)
            upload_mission(link, vehicle.sysid, whole, **STEP)              # in AUTO, driving: verified too
            last = len(whole.items) - 1
            assert events.wait(lambda seen: last in [v for k, v in seen if k == "reached"],
                               vehicle.wall_s(120.0)), events.seen
            assert events.wait(_complete, vehicle.wall_s(10.0)), events.seen
        finally:
            events.close()
        with events.lock:
            seen = list(events.seen)
        reached = [v for k, v in seen if k == "reached"]
        assert _distinct(reached) == list(range(1, last + 1)), reached       # every waypoint, in order
        done = [i for i, (k, v) in enumerate(seen) if k == "text" and "Mission Complete" in v]
        assert len(done) == 1 and done[0] > seen.index(("reached", last)), seen   # no stop before the end
        assert len(download_mission(link, vehicle.sysid, timeout_s=1.0, retries=3).items) == len(whole.items)


def test_a_rover_that_finished_its_first_items_is_started_again_where_they_end(vehicle):
    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        whole = _zigzag(*_here(link, vehicle.sysid))
        first = Mission(whole.vehicle_id, whole.flavour, whole.items[:4], whole.home)
        events = Events(link, vehicle.sysid)
        try:
            upload_mission(link, vehicle.sysid, first, **STEP)
            start_mission(link, vehicle.sysid, **STEP)
            assert events.wait(_complete, vehicle.wall_s(60.0)), events.seen   # it holds at item 3
            mark = len(events.seen)
            upload_mission(link, vehicle.sysid, whole, **STEP)
            time.sleep(vehicle.wall_s(2.0))
            assert events.reached()[-1] == 3, events.seen                        # it did not go on by itself
            start_mission(link, vehicle.sysid, first_item=4, **STEP)
            last = len(whole.items) - 1
            assert events.wait(lambda seen: ("reached", last) in seen[mark:], vehicle.wall_s(120.0)), events.seen
        finally:
            events.close()
        with events.lock:
            after = [v for k, v in events.seen[mark:] if k == "reached"]
        assert _distinct(after) == list(range(4, last + 1)), after
