"""The driving model without a network: speed, acceleration, corners, pivots, the car's circle."""

from __future__ import annotations

import math

import pytest

from fleet.mock import geo
from fleet.mock.dynamics import Driver
from fleet.mock.navigator import Kinematics
from fleet.mock.params import ParamTable

LAT_E7, LON_E7 = 473977000.0, 85456000.0


def _rover(**params) -> tuple[Kinematics, Driver, ParamTable]:
    frame = params.pop("frame", "skid")
    table = ParamTable.defaults(speed_m_s=2.0, radius_m=1.0)
    if frame == "car":
        table.set("SERVO1_FUNCTION", 26)
        table.set("SERVO3_FUNCTION", 70)
    for name, value in params.items():
        assert table.set(name, value), name
    kin = Kinematics(lat_e7=LAT_E7, lon_e7=LON_E7, alt_m=0.0, speed_m_s=table.speed_m_s(), driver=Driver(table.drive))
    return kin, kin.driver, table


def _e7(north: float, east: float) -> tuple[float, float]:
    return geo.move_e7(LAT_E7, LON_E7, north, east)


def _drive(kin, driver, points, dt=0.05, limit_s=200.0):
    """Drive through ``points`` (north, east) as AUTO does; samples (t, north, east, speed, heading, rate)."""
    samples, t = [], 0.0
    e7 = [_e7(*p) for p in points]
    for i, dest in enumerate(e7):
        driver.set_destination(kin, dest, e7[i + 1] if i + 1 < len(e7) else None)
        arrived = False
        while not arrived and t < limit_s:
            _, arrived = driver.advance(kin, dt)
            t += dt
            n, e = geo.offset_ne_m(LAT_E7, LON_E7, kin.lat_e7, kin.lon_e7)
            samples.append((t, n, e, kin.fwd_m_s, kin.heading_deg, kin.yaw_rate_deg_s))
        assert arrived, f"waypoint {i} not reached in {limit_s} s"
    return samples


@pytest.mark.parametrize("wp_speed, cruise, expected", [(1.5, 3.0, 1.5), (0.0, 1.2, 1.2)])
def test_speed_is_wp_speed_or_cruise_speed_when_wp_speed_is_zero(wp_speed, cruise, expected):
    kin, driver, table = _rover(WP_SPEED=wp_speed, CRUISE_SPEED=cruise)
    assert table.speed_m_s() == expected
    samples = _drive(kin, driver, [(30.0, 0.0)])
    top = max(s[3] for s in samples)
    assert expected - 0.05 < top <= expected + 0.02


def test_wp_accel_limits_the_acceleration():
    times = {}
    for accel in (1.0, 0.4):
        kin, driver, _ = _rover(WP_SPEED=2.0, WP_ACCEL=accel)
        samples = _drive(kin, driver, [(40.0, 0.0)])
        rates = [(b[3] - a[3]) / (b[0] - a[0]) for a, b in zip(samples, samples[1:])]
        assert max(rates) <= accel * 1.1
        times[accel] = next(s[0] for s in samples if s[3] > 1.9)
    assert times[0.4] > 1.6 * times[1.0]          # (the jerk phases take 1 s at either)


def test_skid_pivots_in_place_when_the_heading_error_exceeds_wp_pivot_angle():
    kin, driver, _ = _rover(WP_PIVOT_RATE=45)
    samples = _drive(kin, driver, [(0.0, 10.0)])          # due east, facing north: 90 degrees
    turning = [s for s in samples if 5.0 < s[4] < 80.0]
    assert turning, "never turned"
    assert max(math.hypot(s[1], s[2]) for s in turning) < 0.02      # turned on the spot
    assert max(abs(s[5]) for s in samples) <= 45.0 + 1e-6           # at WP_PIVOT_RATE at most
    assert samples[-1][2] > 9.0                                      # then drove there


def test_skid_without_pivot_turns_while_driving():
    kin, driver, _ = _rover(WP_PIVOT_ANGLE=0)
    samples = _drive(kin, driver, [(0.0, 10.0)])
    turning = [s for s in samples if 5.0 < s[4] < 80.0]
    assert max(math.hypot(s[1], s[2]) for s in turning) > 0.3       # it moved while turning


def test_car_cannot_turn_in_place_or_tighter_than_its_turning_circle():
    kin, driver, table = _rover(frame="car", WP_SPEED=1.0, WP_RADIUS=0.5)
    assert not table.drive().skid
    # a zig-zag of 1 m legs with a reversal: far tighter than the car can drive
    samples = _drive(kin, driver, [(3.0, 0.0), (3.0, 1.0), (0.0, 1.0), (0.0, 2.0), (2.0, 2.0)])
    for t, n, e, speed, heading, rate in samples:
        assert abs(math.radians(rate)) <= abs(speed) / 0.9 + 1e-6        # curvature <= 1 / TURN_RADIUS
    # curvature measured from the track itself: heading change over distance driven
    curv = []
    for a, b in zip(samples, samples[1:]):
        step = math.hypot(b[1] - a[1], b[2] - a[2])
        if step > 0.02:
            turn = abs((b[4] - a[4] + 180.0) % 360.0 - 180.0)
            curv.append(math.radians(turn) / step)
    assert max(curv) < 1.0 / 0.9 * 1.05
    assert max(curv) > 0.8 / 0.9                                     # and it did turn hard
    stopped_turning = [s for s in samples if abs(s[3]) < 1e-3 and abs(s[5]) > 1e-3]
    assert not stopped_turning


def test_fast_waypoint_cuts_the_corner_inside_the_radius_a_stop_waypoint_does_not():
    kin, driver, _ = _rover(frame="car", WP_SPEED=3.0, WP_RADIUS=2.0)
    samples = _drive(kin, driver, [(15.0, 0.0), (15.0, 15.0)])
    closest = min(math.hypot(s[1] - 15.0, s[2]) for s in samples)
    assert 0.2 < closest < 2.0                 # cut, but not by more than WP_RADIUS
    slowest = min(s[3] for s in samples if 8.0 < s[1] and s[2] < 8.0)
    assert 0.5 < slowest < 2.9                 # slowed for the corner, did not stop
    kin, driver, _ = _rover(WP_SPEED=3.0, WP_RADIUS=0.5)   # skid: 90 degrees > WP_PIVOT_ANGLE, stops
    samples = _drive(kin, driver, [(15.0, 0.0), (15.0, 15.0)])
    assert min(math.hypot(s[1] - 15.0, s[2]) for s in samples) < 0.5


def test_stop_waypoint_is_reached_inside_wp_radius():
    for radius in (0.5, 2.0):
        kin, driver, _ = _rover(WP_RADIUS=radius)
        dest = _e7(0.0, 12.0)
        driver.set_destination(kin, dest, None)
        arrived, t = False, 0.0
        while not arrived:
            _, arrived = driver.advance(kin, 0.05)
            t += 0.05
            assert t < 60
        n, e = geo.offset_ne_m(kin.lat_e7, kin.lon_e7, *dest)
        assert math.hypot(n, e) <= radius


def test_a_reversed_car_backs_to_its_waypoint_facing_the_way_it_came():
    kin, driver, _ = _rover(frame="car", TURN_RADIUS=1.0)
    _drive(kin, driver, [(10.0, 0.0)])                     # north, forwards
    assert abs(math.remainder(kin.heading_deg, 360.0)) < 10.0
    driver.set_reverse(kin, True)
    samples = _drive(kin, driver, [(4.0, 1.0)])             # backwards, a little east
    n, e = geo.offset_ne_m(LAT_E7, LON_E7, kin.lat_e7, kin.lon_e7)
    assert math.hypot(n - 4.0, e - 1.0) < 1.1                # within WP_RADIUS (1 m) and a little
    assert min(s[3] for s in samples) < -1.0                 # it drove backwards at speed
    assert all(abs(math.remainder(s[4], 360.0)) < 45.0 for s in samples)   # still facing north
    driver.set_reverse(kin, False)
    samples = _drive(kin, driver, [(12.0, 1.0)])
    assert max(s[3] for s in samples) > 1.0 and abs(math.remainder(kin.heading_deg, 360.0)) < 20.0
