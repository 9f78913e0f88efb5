"""Parameters over MAVLink: Rover 4.7's names, types and frame defaults; PARAM_SET changing the drive."""

from __future__ import annotations

import math
import time

import pytest

from fleet.mock import MockFleet, RoverSpec


LAT, LON = 47.3977, 8.5456


def _read(g, name: str, sysid: int = 1):
    g.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    return g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == name, sysid=sysid)


def _yaw_and_offset_while_turning(g, timeout: float = 8.0) -> tuple[float, float]:
    """(largest yaw change from north in degrees, distance from home when the yaw first passed 45)."""
    deadline = time.monotonic() + timeout
    last_pos = (0.0, 0.0)
    offset_at_45 = None
    yaw_max = 0.0
    while time.monotonic() < deadline and yaw_max < 85.0:
        m = g.recv(["ATTITUDE", "LOCAL_POSITION_NED"], 1, sysid=1)
        if m is None:
            continue
        if m.get_type() == "LOCAL_POSITION_NED":
            last_pos = (m.x, m.y)
        else:
            yaw_max = max(yaw_max, abs(math.degrees(m.yaw)))
            if offset_at_45 is None and yaw_max > 45.0:
                offset_at_45 = math.hypot(*last_pos)
    return yaw_max, offset_at_45 if offset_at_45 is not None else 0.0


def test_parameters_read_and_set(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.param_request_list_send(1, 1)
    values = {m.param_id: m.param_value for m in g.collect("PARAM_VALUE", 0.5, sysid=1)}
    assert values["MAV_SYSID"] == 1 and values["MAV_GCS_SYSID"] == 255 and "SYSID_THISMAV" not in values
    assert values["WP_RADIUS"] == 1.0 and values["WP_SPEED"] == 2.0
    g.mav.param_set_send(1, 1, b"WP_SPEED", 3.5, 9)
    assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 3.5
    g.mav.param_request_read_send(1, 1, b"WP_SPEED", -1)
    assert g.recv("PARAM_VALUE", 2, sysid=1).param_value == 3.5
    g.mav.param_set_send(1, 1, b"WP_SPEED", 2.0, 9)
    assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 2.0


def test_parameters_have_rover_47_names_types_and_frame_defaults(gcs):
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, frame="car"),
             RoverSpec(sysid=2, home_lat_deg=LAT, home_lon_deg=LON, frame="skid")]
    with MockFleet.spawn(specs) as fleet:
        car, skid = gcs(fleet.rovers[0].url), gcs(fleet.rovers[1].url)
        expected = {  # name: (car value, skid value, MAV_PARAM_TYPE)
            "WP_SPEED": (5.0, 3.0, 9), "CRUISE_SPEED": (5.0, 3.0, 9), "WP_RADIUS": (3.0, 3.0, 9),
            "WP_ACCEL": (0.0, 0.0, 9), "ATC_TURN_MAX_G": (0.6, 0.6, 9), "WP_PIVOT_ANGLE": (60, 60, 4),
            "WP_PIVOT_RATE": (60, 60, 4), "SERVO1_FUNCTION": (26, 73, 4), "SERVO3_FUNCTION": (70, 74, 4),
            "MAV_SYSID": (1, 2, 4), "MAV_GCS_SYSID": (255, 255, 4), "MIS_RESTART": (0, 0, 2),
            "PSC_POS_P": (0.2, 0.2, 9), "PSC_VEL_P": (1.0, 1.0, 9)}
        for name, (car_value, skid_value, kind) in expected.items():
            for g, sysid, value in ((car, 1, car_value), (skid, 2, skid_value)):
                m = _read(g, name, sysid)
                assert m is not None, name
                assert m.param_value == pytest.approx(value, abs=1e-6) and m.param_type == kind, (name, m)
                assert m.param_index == 65535                       # answered by name, as ArduPilot does
        car.mav.param_request_read_send(1, 1, b"SYSID_THISMAV", -1)  # gone in 4.7: no answer
        assert car.recv("PARAM_VALUE", 0.5, cond=lambda m: m.param_id == "SYSID_THISMAV", sysid=1) is None
        car.mav.param_request_list_send(1, 1)
        listed = car.collect("PARAM_VALUE", 0.5, sysid=1)
        assert {m.param_id for m in listed} >= set(expected)
        assert sorted(m.param_index for m in listed) == list(range(listed[0].param_count))
        car.mav.param_set_send(1, 1, b"MIS_RESTART", 1, 2)
        m = car.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "MIS_RESTART", sysid=1)
        assert m.param_value == 1 and m.param_index == 65535


def test_param_set_changes_the_driving_speed(gcs):
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, frame="skid", time_scale=10.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        g.fast_streams()
        g.mav.param_set_send(1, 1, b"WP_SPEED", 1.0, 9)
        assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 1.0
        g.start_mission(LAT, LON, [(6.0, 0.0), (18.0, 0.0), (36.0, 0.0)])
        assert g.recv("MISSION_ITEM_REACHED", 10, sysid=1).seq == 1
        slow = g.collect("LOCAL_POSITION_NED", 0.3, sysid=1)
        g.mav.param_set_send(1, 1, b"WP_SPEED", 3.0, 9)         # from the next leg not yet begun
        assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 3.0
        fast = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and g.recv("STATUSTEXT", 0.05, sysid=1,
                                                     cond=lambda m: m.text == "Mission Complete") is None:
            fast += g.collect("LOCAL_POSITION_NED", 0.1, sysid=1)
    assert max(math.hypot(m.vx, m.vy) for m in slow) <= 1.05
    assert max(math.hypot(m.vx, m.vy) for m in fast) > 2.0


def test_param_set_servo_functions_turn_a_skid_rover_into_a_car(gcs):
    """Facing north, a waypoint due east: skid steering pivots on the spot, a car drives a curve."""
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, frame="skid", time_scale=5.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        g.fast_streams()
        g.start_mission(LAT, LON, [(0.0, 8.0)])
        pivot = _yaw_and_offset_while_turning(g)
        assert pivot[0] > 60.0 and pivot[1] < 0.05                   # turned 60+ degrees on the spot
        assert g.recv("STATUSTEXT", 10, cond=lambda m: m.text == "Mission Complete", sysid=1) is not None
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        g.fast_streams()
        for name, value in (("SERVO1_FUNCTION", 26), ("SERVO3_FUNCTION", 70)):
            g.mav.param_set_send(1, 1, name.encode(), value, 4)
            assert g.recv("PARAM_VALUE", 2, cond=lambda m, n=name: m.param_id == n, sysid=1).param_value == value
        g.start_mission(LAT, LON, [(0.0, 8.0)])
        car = _yaw_and_offset_while_turning(g)
        assert car[1] > 0.5                                         # it had to drive to turn
