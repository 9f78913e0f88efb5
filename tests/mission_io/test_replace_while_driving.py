"""A replacement mission for a rover that drives in AUTO: hold first, upload, start from item 1.

On the mock rover (ArduPilot flavour): not held, it prints "restarted command" per item, as
ArduPilot does; held, it is in HOLD in every heartbeat seen during the upload, prints no
"restarted command", and after the start its first reported item is 1 and it is in AUTO. The same sequence on ArduPilot SITL: tests/sitl/test_params_sitl.py.
"""

from __future__ import annotations

import os
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.protocol import hold_if_driving, is_driving, start_mission, upload_mission  # noqa: E402

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.5, retries=3)
ROVER_HOLD, ROVER_AUTO = 4, 10


def _mission(n: int, step_deg: float, vid: str = "ugv1") -> Mission:
    wps = [Waypoint(47.0 + step_deg * i, 8.0 + step_deg * (i % 2), 0.0, None, 0.0) for i in range(n)]
    return Mission.from_waypoints(vid, wps, "ardupilot")


class Watch:
    """Heartbeat modes, MISSION_CURRENT and STATUSTEXT of one system, with arrival times."""

    def __init__(self, link: MavLink, sysid: int) -> None:
        self.lock = threading.Lock()
        self.modes: list[tuple[float, int]] = []
        self.current: list[tuple[float, int]] = []
        self.texts: list[str] = []
        self.handle = link.subscribe(sysid, self._on)

    def _on(self, msg) -> None:
        t = time.monotonic()
        kind = msg.get_type()
        with self.lock:
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.modes.append((t, msg.custom_mode))
            elif kind == "MISSION_CURRENT":
                self.current.append((t, msg.seq))
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)

    def wait(self, what, timeout: float = 20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                got = what(self)
            if got:
                return got
            time.sleep(0.02)
        raise AssertionError(f"condition not met within {timeout} s")


def test_replacement_upload_holds_the_driving_rover_then_starts_at_item_1():
    spec = RoverSpec(sysid=1, speed_m_s=2.0, upload_item_interval_ms=20.0, **HOME)
    with MockFleet.spawn([spec]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            watch = Watch(link, 1)
            first = _mission(12, 2e-4)  # ~22 m legs: minutes of driving
            upload_mission(link, 1, first, **FAST)
            start_mission(link, 1, **FAST)
            watch.wait(lambda w: any(seq >= 2 for _, seq in w.current))
            watch.wait(lambda w: w.modes and w.modes[-1][1] == ROVER_AUTO and link.heartbeat(1).armed)
            assert is_driving(link, 1)

            # Not held, the rover restarts its command for every item it receives (as ArduPilot does).
            t0 = time.monotonic()
            upload_mission(link, 1, _mission(30, 1.5e-5), **FAST)
            time.sleep(0.3)
            with watch.lock:
                unheld = [x for x in watch.texts if "restarted command" in x]
            assert len(unheld) >= 10, len(unheld)
            start_mission(link, 1, **FAST)
            watch.wait(lambda w: is_driving(link, 1))
            with watch.lock:
                watch.texts.clear()

            assert hold_if_driving(link, 1, **FAST) is True
            replacement = _mission(100, 1e-5)  # 100 items at ~20 ms each: heartbeats during the upload
            t_up = time.monotonic()
            result = upload_mission(link, 1, replacement, **FAST)
            t_done = time.monotonic()
            assert result.verified and t_done - t_up > 1.2
            start_mission(link, 1, **FAST)
            t_start = time.monotonic()
            watch.wait(lambda w: any(t > t_start and mode == ROVER_AUTO for t, mode in w.modes))
            watch.wait(lambda w: any(t > t_start for t, _ in w.current))
            with watch.lock:
                during = [mode for t, mode in watch.modes if t_up <= t <= t_done]
                after = [seq for t, seq in watch.current if t > t_start]
                restarted = [x for x in watch.texts if "restarted command" in x]
            assert during and set(during) == {ROVER_HOLD}, during
            assert after[0] == 1, after
            assert restarted == []


def test_a_rover_not_driving_is_not_sent_a_hold():
    with MockFleet.spawn([RoverSpec(sysid=2, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(2, timeout=5.0)
            sent = []
            link.add_tap(lambda d, sysid, raw, t: sent.append(raw) if d == "tx" and sysid == 2 else None)
            assert not is_driving(link, 2)
            assert hold_if_driving(link, 2, **FAST) is False
            assert sent == []


def test_upload_fleet_holds_a_driving_rover_and_starts_it_only_when_asked():
    from mission_io.upload_many import VehicleTarget, upload_fleet

    with MockFleet.spawn([RoverSpec(sysid=3, upload_item_interval_ms=1.0, **HOME)]) as fleet:
        rover = fleet.rovers[0]
        with MavLink(rover.url) as link:
            link.wait_heartbeat(3, timeout=5.0)
            watch = Watch(link, 3)
            target = [VehicleTarget("ugv3", rover.url, 3)]
            out = upload_fleet({"ugv3": _mission(6, 2e-4, "ugv3")}, target, links={rover.url: link}, start=True, **FAST)
            assert out["ugv3"].ok and out["ugv3"].started and not out["ugv3"].held
            watch.wait(lambda w: is_driving(link, 3))
            out = upload_fleet({"ugv3": _mission(6, 1e-4, "ugv3")}, target, links={rover.url: link}, **FAST)
            assert out["ugv3"].ok and out["ugv3"].held and not out["ugv3"].started
            t = time.monotonic()
            watch.wait(lambda w: any(tm > t + 0.2 for tm, _ in w.modes), 5)
            with watch.lock:
                assert [m for tm, m in watch.modes if tm > t + 0.2][-1] == ROVER_HOLD  # left holding
            out = upload_fleet({"ugv3": _mission(6, 1e-4, "ugv3")}, target, links={rover.url: link}, start=True,
                               **FAST)
            assert out["ugv3"].ok and out["ugv3"].started and not out["ugv3"].held  # holding: not driving
