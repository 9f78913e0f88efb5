"""The path's legs: rest-to-rest speed profiles within the speed, acceleration and jerk; legs along their line."""

from __future__ import annotations

import math

import pytest

from fleet.mock.legs import Leg, Profile


def test_profile_is_rest_to_rest_within_speed_and_acceleration():
    p = Profile.plan(20.0, 3.0, 1.0, 1.0)
    assert p.at(0.0) == (0.0, 0.0, 0.0) and p.at(p.duration_s)[:2] == (20.0, 0.0)
    speeds = [p.at(k * 0.01)[1] for k in range(int(p.duration_s * 100) + 1)]
    assert max(speeds) == pytest.approx(3.0, abs=1e-6)
    assert max(abs(b - a) / 0.01 for a, b in zip(speeds, speeds[1:])) <= 1.0 + 1e-6
    short = Profile.plan(1.0, 3.0, 1.0, 1.0)          # too short to reach the speed
    assert short.peak_m_s < 1.0 and short.at(short.duration_s)[0] == 1.0


def test_a_leg_runs_its_profile_along_its_line():
    leg = Leg((0.0, 0.0), (3.0, 4.0), 1.0, 2.0)
    assert leg.length_m == pytest.approx(5.0) and leg.unit == pytest.approx((0.6, 0.8))
    assert not leg.finished and leg.remaining_s == pytest.approx(leg.profile.duration_s)
    leg.elapsed_s = leg.profile.duration_s / 2
    s, v, a = leg.state()
    assert s == pytest.approx(2.5) and 0.0 < v <= 2.0
    leg.elapsed_s = leg.profile.duration_s
    assert leg.finished and leg.state()[:2] == (5.0, 0.0)


def test_a_slower_acceleration_makes_a_longer_leg():
    quick, slow = Leg((0.0, 0.0), (20.0, 0.0), 1.0, 3.0), Leg((0.0, 0.0), (20.0, 0.0), 0.4, 3.0)
    assert slow.profile.duration_s > quick.profile.duration_s
    assert math.isclose(slow.profile.at(slow.profile.duration_s)[0], 20.0)


def test_a_leg_of_no_length_is_done_at_once():
    leg = Leg((1.0, 1.0), (1.0, 1.0), 1.0, 2.0)
    assert leg.length_m == 0.0 and leg.unit == (0.0, 0.0) and leg.finished
