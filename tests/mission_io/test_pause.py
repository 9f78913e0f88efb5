"""Hold a driving mock rover mid-mission and let it drive on (``mission_io.pause``), both flavours.

ArduPilot Rover 4.7 answers MAV_CMD_DO_PAUSE_CONTINUE with MAV_RESULT_UNSUPPORTED (the mock does
too; the same on SITL: tests/sitl/test_wire.py), so the hold falls back to mode HOLD and the resume
is mode AUTO, which continues at the item it was driving to. PX4: AUTO.LOITER, then AUTO.MISSION.
"""

from __future__ import annotations

import math
import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.pause import HoldMethod, pause_vehicle, resume_vehicle  # noqa: E402
from mission_io.protocol import start_mission, upload_mission  # noqa: E402

FAST = dict(timeout_s=0.5, retries=3)


class Telemetry:
    def __init__(self, link: MavLink, sysid: int) -> None:
        self.lock = threading.Lock()
        self.speeds: list[tuple[float, float]] = []
        self.current: list[int] = []
        link.subscribe(sysid, self._on)

    def _on(self, msg) -> None:
        with self.lock:
            if msg.get_type() == "GLOBAL_POSITION_INT":
                self.speeds.append((time.monotonic(), math.hypot(msg.vx, msg.vy) / 100.0))
            elif msg.get_type() == "MISSION_CURRENT":
                self.current.append(msg.seq)

    def speed_after(self, t: float, timeout: float = 5.0) -> float:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                later = [s for tm, s in self.speeds if tm > t]
            if len(later) >= 2:
                return later[-1]
            time.sleep(0.02)
        raise AssertionError("no position after the command")

    def reaches(self, pred, timeout: float = 10.0) -> bool:
        """Does a position reported from now on have a speed (m/s) satisfying ``pred``, within ``timeout``?
        (An event, not a time: a loaded machine's mock rover starts and stops later.)"""
        t, deadline = time.monotonic(), time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if any(pred(s) for tm, s in self.speeds if tm > t):
                    return True
            time.sleep(0.02)
        return False


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_pause_holds_the_rover_and_resume_drives_on_to_the_same_item(flavour):
    spec = RoverSpec(sysid=4, flavour=flavour, speed_m_s=2.0, time_scale=2.0, home_lat_deg=47.0, home_lon_deg=8.0)
    with MockFleet.spawn([spec]) as fleet, MavLink(fleet.rovers[0].url) as link:
        link.wait_heartbeat(4, timeout=5.0)
        tele = Telemetry(link, 4)
        from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates
        request_rates(link, 4, {MSG_GLOBAL_POSITION_INT: 10.0})
        wps = [Waypoint(47.0 + 3e-4 * i, 8.0, 0.0, None, 0.0) for i in range(4)]   # ~33 m legs
        upload_mission(link, 4, Mission.from_waypoints("ugv4", wps, flavour), **FAST)
        start_mission(link, 4, flavour=flavour, **FAST)
        assert tele.reaches(lambda v: v > 1.0)
        with tele.lock:
            before = tele.current[-1]
        method = pause_vehicle(link, 4, flavour=flavour, **FAST)
        assert method == HoldMethod.MODE          # Rover 4.7 and the mock: no DO_PAUSE_CONTINUE
        assert tele.reaches(lambda v: v < 0.05)
        assert tele.speed_after(time.monotonic() + 0.3) < 0.05    # and stays held
        assert link.heartbeat(4).armed
        resume_vehicle(link, 4, method, flavour=flavour, **FAST)
        assert tele.reaches(lambda v: v > 1.0)
        with tele.lock:
            after = tele.current[-1]
        assert after == before          # the same item, not the mission's start


def test_without_the_pause_command_only_the_mode_is_sent():
    from pymavlink.dialects.v20 import ardupilotmega as dialect

    spec = RoverSpec(sysid=5, home_lat_deg=47.0, home_lon_deg=8.0)
    with MockFleet.spawn([spec]) as fleet, MavLink(fleet.rovers[0].url) as link:
        link.wait_heartbeat(5, timeout=5.0)
        parser = dialect.MAVLink(None)
        commands: list[int] = []
        link.add_tap(lambda d, sysid, raw, t: commands.extend(
            m.command for m in (parser.parse_buffer(raw) or []) if m.get_type() == "COMMAND_LONG") if d == "tx" else None)
        assert pause_vehicle(link, 5, try_pause_command=False, **FAST) == HoldMethod.MODE
        assert commands == [176]                       # MAV_CMD_DO_SET_MODE alone
        commands.clear()
        assert pause_vehicle(link, 5, **FAST) == HoldMethod.MODE
        assert commands == [193, 176]                  # DO_PAUSE_CONTINUE refused, then the mode
