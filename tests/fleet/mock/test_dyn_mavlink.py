"""Driving over MAVLink: parameters with Rover 4.7 names, PARAM_SET changing the drive, pivots, stuck."""

from __future__ import annotations

import math
import time

import pytest

from fleet.mock import MockFleet, RoverSpec

LAT, LON = 47.3977, 8.5456
NORTH_1M = 1.0 / 111_319.5
EAST_1M = 1.0 / 75_300.0


def _fast_streams(g, sysid: int = 1) -> None:
    for msg_id in (30, 32):                        # ATTITUDE, LOCAL_POSITION_NED every 20 ms (wall)
        assert g.command(sysid, 511, msg_id, 20_000).result == 0


def _start(g, points_ne, sysid: int = 1) -> None:
    items = [g.item(sysid, 0, LAT, LON, current=1)]
    items += [g.item(sysid, i + 1, LAT + n * NORTH_1M, LON + e * EAST_1M) for i, (n, e) in enumerate(points_ne)]
    assert g.upload(sysid, items)[0] == 0
    assert g.command(sysid, 400, 1).result == 0
    assert g.command(sysid, 176, 1, 10).result == 0       # AUTO


def _read(g, name: str, sysid: int = 1):
    g.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    return g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == name, sysid=sysid)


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
        _fast_streams(g)
        g.mav.param_set_send(1, 1, b"WP_SPEED", 1.0, 9)
        assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 1.0
        _start(g, [(6.0, 0.0), (18.0, 0.0), (36.0, 0.0)])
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
        _fast_streams(g)
        _start(g, [(0.0, 8.0)])
        pivot = _yaw_and_offset_while_turning(g)
        assert pivot[0] > 60.0 and pivot[1] < 0.05                   # turned 60+ degrees on the spot
        assert g.recv("STATUSTEXT", 10, cond=lambda m: m.text == "Mission Complete", sysid=1) is not None
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        _fast_streams(g)
        for name, value in (("SERVO1_FUNCTION", 26), ("SERVO3_FUNCTION", 70)):
            g.mav.param_set_send(1, 1, name.encode(), value, 4)
            assert g.recv("PARAM_VALUE", 2, cond=lambda m, n=name: m.param_id == n, sysid=1).param_value == value
        _start(g, [(0.0, 8.0)])
        car = _yaw_and_offset_while_turning(g)
        assert car[1] > 0.5                                         # it had to drive to turn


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


def test_stuck_rover_heartbeats_but_makes_no_progress(gcs):
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, stuck_at_s=0.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        _fast_streams(g)
        _start(g, [(20.0, 0.0)])
        assert g.recv("STATUSTEXT", 2, cond=lambda m: m.text == "Mission: 1 WP", sysid=1) is not None
        beats = g.collect("HEARTBEAT", 2.2, sysid=1)
        assert len(beats) >= 2
        assert all(hb.custom_mode == 10 and hb.base_mode & 128 for hb in beats)   # AUTO, armed
        positions = g.collect("LOCAL_POSITION_NED", 0.5, sysid=1)
        assert positions and max(math.hypot(p.x, p.y) for p in positions) < 0.01
        current = g.recv("MISSION_CURRENT", 3, sysid=1)
        assert current.seq == 1 and current.mission_state == 3                   # still ACTIVE
        assert g.recv("MISSION_ITEM_REACHED", 0.5, sysid=1) is None
    moving = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, stuck_at_s=1.5)
    with MockFleet.spawn([moving]) as fleet:       # the same mission moves until the fault starts
        g = gcs(fleet.rovers[0].url)
        _fast_streams(g)
        _start(g, [(200.0, 0.0)])
        moved = g.recv("LOCAL_POSITION_NED", 3, cond=lambda m: m.x > 1.0, sysid=1)
        assert moved is not None
        time.sleep(1.6)
        g.drain()
        a = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        time.sleep(0.5)
        g.drain()
        b = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert a.x > 1.0 and b.x == a.x and g.recv("HEARTBEAT", 2, sysid=1) is not None


def test_a_slow_rover_drives_its_mission_at_the_fraction_of_its_speed(gcs):
    import pytest

    from fleet.mock.errors import MockSpecError

    with pytest.raises(MockSpecError, match="speed_factor"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, speed_factor=0.0)
    cruise = {}
    for factor in (1.0, 0.5):
        spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, speed_m_s=2.0,
                         speed_factor=factor)
        with MockFleet.spawn([spec]) as fleet:
            g = gcs(fleet.rovers[0].url)
            _fast_streams(g)
            _start(g, [(200.0, 0.0)])
            assert g.recv("LOCAL_POSITION_NED", 5, cond=lambda m: m.x > 20.0, sysid=1) is not None   # cruising
            cruise[factor] = max(math.hypot(p.vx, p.vy) for p in g.collect("LOCAL_POSITION_NED", 0.5, sysid=1))
    assert cruise[1.0] == pytest.approx(2.0, abs=0.1) and cruise[0.5] == pytest.approx(1.0, abs=0.1), cruise
