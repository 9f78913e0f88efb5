"""The pure part of live separation: predictions, who waits, wait cycles, back-off routes."""

from __future__ import annotations

import dataclasses

from fleet.separation import (Body, SeparationConfig, advanced, back_off_route, decide, leg_speeds_m_s, priority_key,
                              times, trajectory, wait_cycles, whole_route_clear)

CFG = SeparationConfig()


def mover(v, x, y, route, length=10.0, **kw):
    return Body(vehicle=v, x_m=x, y_m=y, radius_m=0.3, speed_m_s=1.0, route=((x, y),) + tuple(route),
                priority=priority_key(v, length), **kw)


def test_crossing_the_lower_priority_rover_waits_and_the_other_drives_on():
    a = mover("ugv1", 0.0, 5.0, [(10.0, 5.0)])
    b = mover("ugv2", 5.0, 0.0, [(5.0, 10.0)])
    d = decide([a, b], CFG)
    assert not d["ugv1"].hold
    assert d["ugv2"].hold and d["ugv2"].blocker == "ugv1" and d["ugv2"].gap_m < CFG.separation_m
    # the longer route goes first whatever the id
    d = decide([a, mover("ugv2", 5.0, 0.0, [(5.0, 10.0)], length=20.0)], CFG)
    assert d["ugv1"].hold and not d["ugv2"].hold


def test_far_apart_or_driving_apart_is_no_conflict():
    a = mover("ugv1", 0.0, 0.0, [(-10.0, 0.0)])
    b = mover("ugv2", 0.7, 0.0, [(10.0, 0.0)])     # parked closer than the separation, driving apart
    assert not any(x.hold for x in decide([a, b], CFG).values())
    c = mover("ugv3", 0.0, 30.0, [(10.0, 30.0)])
    assert not decide([a, c], CFG)["ugv3"].hold


def test_head_on_both_wait_and_that_is_a_wait_cycle():
    a = mover("ugv1", 0.0, 0.0, [(20.0, 0.0)])
    b = mover("ugv2", 4.0, 0.0, [(-20.0, 0.0)])
    d = decide([a, b], CFG)
    assert d["ugv1"].hold and d["ugv2"].hold
    assert wait_cycles(d, set()) == [("ugv1", "ugv2")]


def test_a_lost_rover_stands_and_a_rover_waiting_for_it_waits_for_ever():
    dead = Body(vehicle="ugv3", x_m=5.0, y_m=0.0, radius_m=0.5)
    a = mover("ugv1", 3.0, 0.0, [(10.0, 0.0)])
    d = decide([a, dead], CFG)
    assert d["ugv1"].hold and d["ugv1"].blocker == "ugv3" and "ugv3" not in d
    assert wait_cycles(d, {"ugv3"}) == [("ugv1",)]


def test_a_held_rover_needs_the_release_margin_to_go_again():
    dead = Body(vehicle="ugv3", x_m=5.0, y_m=1.25, radius_m=0.3)     # passing at a gap of 0.65 m
    assert not decide([mover("ugv1", 0.0, 0.0, [(10.0, 0.0)]), dead], CFG)["ugv1"].hold
    dead = Body(vehicle="ugv3", x_m=5.0, y_m=1.05, radius_m=0.3)     # 0.45 m: enough to go, not to be let go
    assert not decide([mover("ugv1", 0.0, 0.0, [(10.0, 0.0)]), dead], CFG)["ugv1"].hold
    assert decide([mover("ugv1", 0.0, 0.0, [(10.0, 0.0)], held=True), dead], CFG)["ugv1"].hold


def test_back_off_goes_back_along_the_track_out_of_the_corridor_then_on():
    track = [(0.0, 5.0), (0.0, 3.0), (0.0, 1.0), (1.0, 0.0), (3.0, 0.0), (5.0, 0.0), (7.0, 0.0)]
    corridor = [(12.0, 0.0), (-5.0, 0.0)]             # the other comes along y = 0
    route, stop = back_off_route(track, [(-5.0, 0.0)], corridor, clear_m=1.5)
    assert route[stop] == (0.0, 3.0)                  # the first point of the track 1.5 m off y = 0
    assert route[0] == (7.0, 0.0) and route[-1] == (-5.0, 0.0)
    assert route[stop + 1:stop + 4] == ((0.0, 1.0), (1.0, 0.0), (3.0, 0.0))   # back the same way
    # the back-off point is held until the whole route is clear of the other
    b = Body(vehicle="ugv2", x_m=0.0, y_m=3.0, radius_m=0.3, speed_m_s=1.0, route=route[stop:], stop_at=0,
             priority=priority_key("ugv2", 0.0, demoted=True))
    a = mover("ugv1", 2.0, 0.0, [(-5.0, 0.0)])
    assert not whole_route_clear(b, [a, b], CFG)
    d = decide([a, b], CFG)
    assert not d["ugv1"].hold and d["ugv2"].hold and d["ugv2"].at_stop
    far = mover("ugv1", -20.0, 0.0, [(-25.0, 0.0)])
    assert whole_route_clear(b, [far, b], CFG)


def test_config_is_checked():
    import pytest

    with pytest.raises(ValueError, match="horizon_s"):
        SeparationConfig(horizon_s=0)
    with pytest.raises(ValueError, match="separation_m=-0.1 must be >= 0"):   # was: the default is finite
        SeparationConfig(separation_m=-0.1)
    with pytest.raises(ValueError, match="body_radius_m"):
        SeparationConfig(body_radius_m=-1.0)


def test_a_timed_route_is_predicted_at_its_planned_leg_speeds_and_a_status_moved_on_by_its_age():
    wps = [(0.0, 0.0), (4.0, 0.0), (8.0, 0.0)]
    # 4 m in 8 s, a 2 s hold, then 4 m in 4 s: 0.5 and 1 m/s
    legs = leg_speeds_m_s(wps, (0.0, 8.0, 14.0), (0.0, 2.0, 0.0), speed_m_s=1.0)
    assert legs == (0.5, 1.0)
    b = Body(vehicle="a", x_m=0.0, y_m=0.0, radius_m=0.3, speed_m_s=1.0, route=tuple(wps), leg_speeds_m_s=legs)
    t = times(CFG)
    p = trajectory(b, t)
    assert p[list(t).index(4.0)][0] == 2.0       # half-way along the slow leg after 4 s
    untimed = trajectory(Body(vehicle="a", x_m=0.0, y_m=0.0, radius_m=0.3, speed_m_s=1.0, route=tuple(wps)), t)
    assert untimed[list(t).index(4.0)][0] == 4.0
    assert advanced(wps, 5.0) == ((5.0, 0.0), (8.0, 0.0)) and advanced(wps, 99.0) == ((8.0, 0.0),)


def test_a_planned_hold_at_a_waypoint_is_stood_out_in_the_prediction():
    wps = ((0.0, 0.0), (4.0, 0.0), (8.0, 0.0))
    t = times(CFG)
    waits = Body(vehicle="a", x_m=0.0, y_m=0.0, radius_m=0.3, speed_m_s=2.0, route=wps, dwell_s=(0.0, 1.5, 0.0))
    p = trajectory(waits, t)
    at = {float(x): i for i, x in enumerate(t)}
    assert tuple(p[at[2.0]]) == (4.0, 0.0) and tuple(p[at[3.5]]) == (4.0, 0.0)   # arrived at 2 s, leaves at 3.5 s
    assert p[at[4.5]][0] == 6.0
    # a rover crossing at x = 4.5 passes while the other stands out its hold at x = 4, not where it would be
    crossing = Body(vehicle="b", x_m=4.5, y_m=-4.0, radius_m=0.3, speed_m_s=2.0, route=((4.5, -4.0), (4.5, 4.0)),
                    priority=priority_key("b", 0.0))
    first = Body(vehicle="a", x_m=0.0, y_m=0.0, radius_m=0.3, speed_m_s=2.0, route=wps, dwell_s=(0.0, 1.5, 0.0),
                 priority=priority_key("a", 10.0))
    assert decide([first, crossing], CFG)["b"].hold            # a stands at x = 4 until 3.5 s: b comes too close
    far = Body(vehicle="a", x_m=0.0, y_m=0.0, radius_m=0.3, speed_m_s=2.0, route=((0.0, 0.0), (2.0, 0.0), (8.0, 0.0)),
               dwell_s=(0.0, 3.0, 0.0), priority=priority_key("a", 10.0))
    assert not decide([far, crossing], CFG)["b"].hold           # a waits at x = 2 while b passes x = 4.5


def test_a_driving_rover_held_now_drives_on_for_the_lag_before_it_stands():
    """ugv2 is held for ugv1; ugv3 passes 1.5 m ahead of where ugv2 stands now: clear if a hold acted at
    once, but ugv2 drives on for the lag (1.5 s) and stands in ugv3's way, so ugv3 is held too."""
    a = mover("ugv1", 0.0, 5.0, [(10.0, 5.0)], length=30.0)
    b = mover("ugv2", 5.0, 1.0, [(5.0, 10.0)], length=20.0)
    c = mover("ugv3", 2.0, 2.5, [(10.0, 2.5)], length=5.0)
    now = decide([a, b, c], CFG)
    assert now["ugv2"].hold and now["ugv2"].blocker == "ugv1" and not now["ugv3"].hold
    late = decide([a, b, c], CFG, lag_s=1.5)
    assert late["ugv2"].hold and late["ugv3"].hold and late["ugv3"].blocker == "ugv2"


def test_a_held_rover_let_go_may_start_late_by_the_lag():
    """ugv1, held now, is let go; ugv2 crosses its way 3 s after it passed there: clear if it starts at
    once, not if it may start up to 3 s late."""
    a = mover("ugv1", 0.0, 0.0, [(10.0, 0.0)], length=30.0, held=True)
    b = mover("ugv2", 2.0, -5.0, [(2.0, 10.0)], length=20.0)
    assert not any(d.hold for d in decide([a, b], CFG).values())
    late = decide([a, b], CFG, lag_s=3.0)
    assert not late["ugv1"].hold and late["ugv2"].hold and late["ugv2"].blocker == "ugv1"


def test_a_rover_stopped_at_its_back_off_point_is_held_for_the_one_it_waits_for():
    """Its wait is part of a cycle when that one is held for it in turn (it stopped too close)."""
    backed = Body(vehicle="ugv2", x_m=1.2, y_m=0.3, radius_m=0.3, speed_m_s=1.0, route=((1.2, 0.3), (1.2, 0.3), (5.0, 0.0)),
                  priority=priority_key("ugv2", 5.0, demoted=True), held=True, stop_at=1, stop_for="ugv1")
    waiting = mover("ugv1", 0.0, 0.0, [(10.0, 0.0)], length=20.0, held=True)
    d = decide([waiting, backed], CFG)
    assert d["ugv2"].hold and d["ugv2"].at_stop and d["ugv2"].blocker == "ugv1"
    assert d["ugv1"].hold and d["ugv1"].blocker == "ugv2"
    assert wait_cycles(d, set()) == [("ugv1", "ugv2")]


def test_a_held_rover_let_go_still_stands_for_the_others_until_it_has_gone():
    """ugv1, held now, may go (its way is clear); ugv2 drives up to where ugv1 stands and would be clear
    of ugv1 driving away, but the resume may fail or come late: ugv2 is held until ugv1 has gone."""
    a = mover("ugv1", 0.0, 0.0, [(10.0, 0.0)], length=30.0, held=True)
    b = mover("ugv2", -3.0, 0.0, [(-0.5, 0.0), (-0.5, 5.0)], length=20.0)
    d = decide([a, b], CFG)
    assert not d["ugv1"].hold and d["ugv2"].hold and d["ugv2"].blocker == "ugv1"
    assert not decide([dataclasses.replace(a, held=False), b], CFG)["ugv2"].hold


def test_a_rover_let_go_but_not_yet_moving_still_stands_for_the_others():
    """Its resume was answered, but a mission's start takes a while more: until it is seen moving the
    others keep clear of where it stands too."""
    a = mover("ugv1", 0.0, 0.0, [(10.0, 0.0)], length=30.0, starting=True)
    b = mover("ugv2", -3.0, 0.0, [(-0.5, 0.0), (-0.5, 5.0)], length=20.0)
    assert decide([a, b], CFG)["ugv2"].hold
    assert not decide([dataclasses.replace(a, starting=False), b], CFG)["ugv2"].hold
