"""fleet.window.first_items: the shortest first window the rover cannot drive through before
the rest of its mission is in; the whole mission where a window is not safe."""

import math

import pytest

from fleet import window as w


def _line(n_wp: int, leg_m: float):
    wps = [(i * leg_m, 0.0) for i in range(n_wp)]
    seq = {i + 1: i for i in range(n_wp)}          # ArduPilot: seq 0 is the home
    return n_wp + 1, seq, wps


def _drive_s(k: int, seq, wps, speed: float) -> float:
    last = max(seq[s] for s in range(1, k) if s in seq)
    return sum(math.dist(a, b) for a, b in zip(wps[:last], wps[1:last + 1])) / speed


@pytest.mark.parametrize("n_wp,leg_m,speed", [(40, 2.0, 2.0), (189, 25.0, 1.0), (60, 0.5, 1.0), (30, 10.0, 5.0)])
def test_the_first_window_is_the_shortest_that_outlasts_the_rest(n_wp, leg_m, speed):
    n, seq, wps = _line(n_wp, leg_m)
    k = w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=speed)
    need = w.MARGIN * 2 * w.ITEM_S * n + w.SLACK_S
    if k == n:   # no window long enough short of the whole: every shorter one is too short
        assert all(_drive_s(j, seq, wps, speed) < need for j in range(w.MIN_ITEMS, n - 1))
        return
    assert w.MIN_ITEMS <= k < n
    assert _drive_s(k, seq, wps, speed) >= need
    assert k == w.MIN_ITEMS or _drive_s(k - 1, seq, wps, speed) < need


def test_px4_short_missions_and_unknown_steering_get_the_whole_mission():
    n, seq, wps = _line(100, 5.0)
    skid = w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=1.0)
    assert skid < n
    car = w.first_items(n, seq, wps, flavour="ardupilot", steering="car", speed_m_s=1.0)   # cars too ...
    assert skid < car < n                                       # ... longer by the drive to CAR_UNDER_WAY
    need = w.MARGIN * 2 * w.ITEM_S * n + w.SLACK_S + w.CAR_UNDER_WAY * 5.0 / 1.0
    assert _drive_s(car, seq, wps, 1.0) >= need > _drive_s(car - 1, seq, wps, 1.0)
    assert w.rest_after("car") == w.CAR_UNDER_WAY and w.rest_after("skid") == -1
    assert w.first_items(n, seq, wps, flavour="ardupilot", steering=None, speed_m_s=1.0) == n
    assert w.first_items(n, seq, wps, flavour="px4", steering="skid", speed_m_s=1.0) == n
    n, seq, wps = _line(2 * w.MIN_ITEMS - 2, 50.0)
    assert w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=1.0) == n


def test_an_unknown_speed_is_taken_as_fast():
    n, seq, wps = _line(100, 2.0)
    slow = w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=0.5)
    unknown = w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=None)
    fast = w.first_items(n, seq, wps, flavour="ardupilot", steering="skid", speed_m_s=w.ASSUMED_SPEED_M_S)
    assert slow < unknown == fast
