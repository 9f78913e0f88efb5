"""Parameters, navigation settings and replacement missions against ArduPilot Rover SITL.

Skipped where the SITL is absent (see tests/sitl/harness.py). Instances 8 (skid) and 9 (car).
"""

from __future__ import annotations

import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from tests.sitl.harness import DEFAULT_HOME, running_sitl, skip_reason  # noqa: E402

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.navsettings import SteeringMismatchError, apply_nav_settings, detect_steering  # noqa: E402
from mission_io.params import ParamNotFoundError, VehicleParams, same_value  # noqa: E402
from mission_io.protocol import hold_if_driving, is_driving, start_mission, upload_mission  # noqa: E402
from mtusp.vehicle import VehicleModel  # noqa: E402

SKID = VehicleModel(steering="skid", robot_radius_m=0.3, clearance_m=0.4, speed_m_s=1.0)
CAR = VehicleModel(steering="car", robot_radius_m=0.3, clearance_m=0.4, turn_radius_m=1.5, speed_m_s=1.0)
PARAMS = dict(timeout_s=0.5, retries=3)
PROTO = dict(timeout_s=1.0, retries=5)
ROVER_HOLD, ROVER_AUTO = 4, 10


@pytest.fixture(scope="module")
def skid():
    with running_sitl(8, sysid=1, model="rover-skid") as sitl:
        with MavLink(sitl.url) as link:
            link.wait_heartbeat(1, timeout=20)
            yield link


@pytest.fixture(scope="module")
def car():
    with running_sitl(9, sysid=2, model="rover") as sitl:
        with MavLink(sitl.url) as link:
            link.wait_heartbeat(2, timeout=20)
            yield link


def test_read_set_read_back_types_and_unknown_names(skid):
    p = VehicleParams(skid, 1, vehicle="sitl-skid", **PARAMS)
    got = p.read_many(["WP_RADIUS", "WP_PIVOT_ANGLE", "FRAME_CLASS", "MAV_SYSID"])
    assert got["WP_RADIUS"].type_name == "REAL32" and got["WP_RADIUS"].index == 65535
    assert got["WP_PIVOT_ANGLE"].type_name == "INT16" and got["FRAME_CLASS"].type_name == "INT8"
    assert got["MAV_SYSID"].value == 1.0
    echo = p.set("WP_RADIUS", 0.35)
    assert same_value(echo.value, 0.35, echo.param_type)
    assert same_value(VehicleParams(skid, 1, **PARAMS).get("WP_RADIUS"), 0.35, 9)
    assert p.set("WP_PIVOT_ANGLE", 45).value == 45.0
    assert VehicleParams(skid, 1, **PARAMS).get("WP_PIVOT_ANGLE") == 45.0
    with pytest.raises(ParamNotFoundError, match="sitl-skid .*SYSID_THISMAV: no such parameter"):
        p.read("SYSID_THISMAV")  # gone in 4.7 (MAV_SYSID now)


def test_skid_rover_detected_and_settings_applied(skid):
    p = VehicleParams(skid, 1, vehicle="ugv1", **PARAMS)
    steering, evidence, _ = detect_steering(p, "ardupilot")
    assert (steering, evidence) == ("skid", "SERVO1_FUNCTION 73, SERVO3_FUNCTION 74")
    cruise = p.get("CRUISE_SPEED")
    report = apply_nav_settings(p, SKID, vehicle="ugv1")
    changed = {c.name: c for c in report.changed}
    assert changed["WP_SPEED"].new == 1.0 and changed["WP_RADIUS"].new == pytest.approx(0.4)
    assert changed["WP_PIVOT_ANGLE"].new == 30.0
    fresh = VehicleParams(skid, 1, **PARAMS)
    assert fresh.get("WP_SPEED") == 1.0 and fresh.get("WP_PIVOT_ANGLE") == 30.0
    assert fresh.get("CRUISE_SPEED") == cruise  # throttle calibration untouched
    assert apply_nav_settings(VehicleParams(skid, 1, **PARAMS), SKID).changed == ()


def test_car_rover_refuses_a_skid_plan_and_takes_a_car_plan(car):
    p = VehicleParams(car, 2, vehicle="ugv2", **PARAMS)
    speed = p.get("WP_SPEED")
    with pytest.raises(SteeringMismatchError) as err:
        apply_nav_settings(p, SKID, vehicle="ugv2")
    assert str(err.value).startswith("vehicle ugv2 is a car-like rover (SERVO1_FUNCTION ")
    assert str(err.value).endswith("but the plan needs skid steering (turns in place); "
                                   "plan with --steering car --turn-radius R")
    assert VehicleParams(car, 2, **PARAMS).get("WP_SPEED") == speed
    report = apply_nav_settings(VehicleParams(car, 2, **PARAMS), CAR, vehicle="ugv2")
    assert report.steering == "car"
    assert {c.name for c in report.changed} >= {"WP_SPEED", "WP_RADIUS"}


def _mission(n: int, step_deg: float, vid: str = "ugv1") -> Mission:
    lat0, lon0 = DEFAULT_HOME[0], DEFAULT_HOME[1]
    wps = [Waypoint(lat0 + step_deg * i, lon0 + step_deg * (i % 2), 0.0, None, 0.0) for i in range(n)]
    return Mission.from_waypoints(vid, wps, "ardupilot")


class Watch:
    def __init__(self, link: MavLink, sysid: int) -> None:
        self.lock = threading.Lock()
        self.modes: list[tuple[float, int]] = []
        self.current: list[tuple[float, int]] = []
        self.texts: list[tuple[float, str]] = []
        link.subscribe(sysid, self._on)

    def _on(self, msg) -> None:
        t = time.monotonic()
        with self.lock:
            kind = msg.get_type()
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.modes.append((t, msg.custom_mode))
            elif kind == "MISSION_CURRENT":
                self.current.append((t, msg.seq))
            elif kind == "STATUSTEXT":
                self.texts.append((t, msg.text))

    def restarts(self, t0: float, t1: float) -> int:
        with self.lock:
            return sum(1 for t, x in self.texts if t0 <= t <= t1 + 0.5 and "restarted command" in x)


def _wait(cond, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.05)


def test_replacement_while_driving_restarts_per_item_unless_held(skid):
    watch = Watch(skid, 1)
    upload_mission(skid, 1, _mission(8, 2e-4), **PROTO)
    start_mission(skid, 1, **PROTO)
    _wait(lambda: is_driving(skid, 1))
    # Without the hold, ArduPilot restarts its command for every item it receives.
    t0 = time.monotonic()
    upload_mission(skid, 1, _mission(30, 1.5e-4), **PROTO)
    t1 = time.monotonic()
    unheld = watch.restarts(t0, t1)
    assert unheld >= 10, unheld
    start_mission(skid, 1, **PROTO)
    _wait(lambda: is_driving(skid, 1))
    # Held first: no restarts, HOLD throughout the upload, then item 1 in AUTO.
    assert hold_if_driving(skid, 1, **PROTO) is True
    t0 = time.monotonic()
    upload_mission(skid, 1, _mission(30, 1e-4), **PROTO)
    t1 = time.monotonic()
    assert watch.restarts(t0, t1) == 0
    with watch.lock:
        during = [m for t, m in watch.modes if t0 <= t <= t1]
    assert set(during) <= {ROVER_HOLD}, during
    start_mission(skid, 1, **PROTO)
    t2 = time.monotonic()
    _wait(lambda: any(t > t2 for t, _ in watch.current), 10)
    with watch.lock:
        first = next(seq for t, seq in watch.current if t > t2)
    assert first == 1 and is_driving(skid, 1)
