"""Progress monitoring: stalled rovers are noticed, recovered or given up.

The monitor's decisions on status records written here (time passed in, no sleeping). A mock
fleet run in which one rover's wheels are stuck: tests/app/test_progress.py.
"""

from __future__ import annotations

import pytest

from fleet.events import RecoveryTried, VehicleStalled
from fleet.progress import NO_PROGRESS, OFF_PATH, Observation, ProgressConfig, ProgressMonitor, Route
from fleet.records import Assignment, RecordError, VehicleStatus

S = 1_000_000_000  # ns per second
ROUTE = ((0.0, 0.0), (2.0, 0.0), (2.0, 10.0), (6.0, 10.0))


class Harness:
    """A monitor with recording callbacks; ``skip_ok`` decides what the bridge answers."""

    def __init__(self, time_scale=1.0, skip_ok=True, **config):
        self.events, self.skips, self.lost = [], [], []
        self.skip_ok = skip_ok
        self.mon = ProgressMonitor(ProgressConfig(**config), speed_m_s=1.0, clearance_m=0.2, robot_radius_m=0.1,
                                   time_scale=time_scale, emit=self.events.append, skip=self._skip,
                                   declare=self._declare)
        self.assignment = Assignment.of_route(vehicle="ugv1", plan_version=3, waypoints_xy=ROUTE)

    def _skip(self, v, version, to):
        self.skips.append((v, version, to))
        return (True, "") if self.skip_ok else (False, "no reply (bridge gone?)")

    def _declare(self, v, t, detail):
        self.lost.append((v, t, detail))
        return ("loss", v)

    def at(self, t_s, x, y, reached=-1, version=3, finished=False, sent_s=None, awaiting=False, assigning=0):
        sent = int((t_s if sent_s is None else sent_s) * S)
        st = VehicleStatus(vehicle="ugv1", sysid=1, time_ns=sent, x_m=x, y_m=y, waypoint_reached=reached,
                           plan_version=version, mission_finished=finished, awaiting_mission=awaiting,
                           assigning=assigning)
        return self.mon.check(int(t_s * S), {"ugv1": Observation(st, self.assignment)})

    def kinds(self):
        return [type(e).__name__ for e in self.events]


def test_route_locates_along_and_across_the_legs_it_drives():
    r = Route.of(ROUTE)
    assert r.target(-1) == 0 and r.target(0) == 1 and r.target(1) == 2 and r.target(9) == 3
    arc, off = r.locate(2.3, 5.0, 2)
    assert arc == pytest.approx(7.0) and off == pytest.approx(0.3)
    assert r.leg_m(2) == pytest.approx(10.0)


def test_window_is_three_leg_times_plus_margin_never_under_ten_seconds():
    h = Harness()
    assert h.mon.window_s(1.0) == 10.0            # 3 x 1 s + 5 s < 10 s
    assert h.mon.window_s(10.0) == pytest.approx(35.0)


def test_a_rover_that_does_not_move_is_stalled_skipped_then_given_up():
    h = Harness()
    assert h.at(0.0, 2.0, 0.4, reached=1) == []   # on leg 1 -> 2 (10 m: window 35 s)
    assert h.at(34.0, 2.0, 0.6, reached=1) == [] and h.events == []
    assert h.at(35.5, 2.0, 0.6, reached=1) == []  # stalled: skip to waypoint 3
    assert h.kinds() == ["VehicleStalled", "RecoveryTried"]
    stalled, tried = h.events
    assert stalled.reason == NO_PROGRESS and stalled.waypoint == 2 and stalled.version == 3
    assert tried.ok and (tried.from_waypoint, tried.to_waypoint) == (2, 3) and h.skips == [("ugv1", 3, 3)]
    # second window: from where it stands to waypoint 3 (about 10.8 m: 37 s)
    assert h.at(60.0, 2.0, 0.6, reached=1) == []
    assert h.at(75.0, 2.0, 0.6, reached=1) == [("loss", "ugv1")]
    (v, t, detail), = h.lost
    assert v == "ugv1" and "no_progress" in detail and "skip to waypoint 3" in detail
    rec, = h.mon.stalls
    assert rec.outcome == "lost" and rec.recovery == "skip 2 -> 3" and rec.recovery_ok


@pytest.mark.parametrize("waiting", [dict(awaiting=True), dict(assigning=3)], ids=["awaiting", "assigning"])
def test_a_rover_waiting_for_its_bridge_is_not_stalled(waiting):
    """Its bridge still uploads the rest of its mission (a slow link, fleet.window), or holds it while
    it starts the mission just installed (five commands: seconds at 300 ms each way): that wait does
    not count; once it is over the window runs again from where it was."""
    h = Harness()
    assert h.at(0.0, 2.0, 0.4, reached=1) == []   # on leg 1 -> 2 (window 35 s)
    assert h.at(20.0, 2.0, 0.6, reached=1, **waiting) == []
    assert h.at(60.0, 2.0, 0.6, reached=1, **waiting) == [] and h.events == []
    assert h.at(90.0, 2.0, 0.6, reached=1) == [] and h.events == []   # 30 s of the 35 s window since
    assert h.at(96.0, 2.0, 0.6, reached=1) == [] and h.kinds() == ["VehicleStalled", "RecoveryTried"]


def test_a_planned_hold_at_the_waypoint_it_stands_at_is_not_a_stall():
    h = Harness()
    h.assignment = Assignment.of_route(vehicle="ugv1", plan_version=3, waypoints_xy=ROUTE, times_s=(0.0, 3.0, 50.0, 54.0),
                              holds_s=(0.0, 30.0, 0.0, 0.0))
    assert h.at(0.0, 2.0, 0.0, reached=1) == []   # at waypoint 1, held there 30 s: window 35 s + 30 s
    assert h.at(64.0, 2.0, 0.0, reached=1) == [] and h.events == []
    assert h.at(65.5, 2.0, 0.0, reached=1) == [] and h.kinds() == ["VehicleStalled", "RecoveryTried"]


def test_an_assignment_carries_its_timing_to_the_mission():
    a = Assignment.of_route(vehicle="ugv1", plan_version=3, waypoints_xy=ROUTE, times_s=[0, 3, 20, 24], holds_s=[2, 0, 0, 0])
    back = Assignment.from_json(a.to_json())
    assert back == a and back.holds_s == (2.0, 0.0, 0.0, 0.0)
    vp = back.plan().vehicles[0]
    assert vp.times_s == (0.0, 3.0, 20.0, 24.0) and vp.holds_s == (2.0, 0.0, 0.0, 0.0)
    assert Assignment.of_route(vehicle="ugv1", plan_version=3, waypoints_xy=ROUTE).plan().vehicles[0].times_s is None
    with pytest.raises(RecordError, match="3 times_s for 4 waypoints"):
        Assignment.of_route(vehicle="ugv1", plan_version=3, waypoints_xy=ROUTE, times_s=[0, 3, 20])


def test_progress_along_the_route_or_a_waypoint_keeps_it_going():
    h = Harness()
    h.at(0.0, 2.0, 0.4, reached=1)
    for k in range(1, 16):                      # 0.6 m every 20 s: slow, but progress
        assert h.at(20.0 * k, 2.0, 0.4 + 0.6 * k, reached=1) == []
    for k in range(16, 21):                     # waypoint 2 reached, on along the last leg
        assert h.at(20.0 * k, 2.0 + 0.6 * (k - 15), 10.0, reached=2) == []
    assert h.events == []


def test_a_recovered_rover_is_cleared_and_tracked_again():
    h = Harness()
    h.at(0.0, 0.5, 0.0, reached=0)              # leg 0 -> 1, 2 m: window 11 s
    h.at(11.5, 0.5, 0.0, reached=0)
    assert h.kinds() == ["VehicleStalled", "RecoveryTried"] and h.skips == [("ugv1", 3, 2)]
    h.at(14.0, 2.0, 1.0, reached=0)             # drove on towards waypoint 2: 2.5 m along the route
    assert h.kinds()[-1] == "StallCleared" and h.lost == []
    assert h.mon.stalls[0].outcome == "recovered"


def test_off_the_path_for_two_seconds_is_a_stall():
    h = Harness()
    h.at(0.0, 2.0, 1.0, reached=1)
    h.at(1.0, 3.0, 2.0, reached=1)              # 1.0 m off: tolerance 0.2 + 0.1 + 0.5 = 0.8 m
    assert h.at(2.5, 3.0, 3.0, reached=1) == [] and h.events == []
    h.at(3.1, 3.0, 3.5, reached=1)
    assert [type(e) for e in h.events] == [VehicleStalled, RecoveryTried]
    assert h.events[0].reason == OFF_PATH and "tolerance 0.80 m" in h.events[0].detail


def test_driving_back_to_the_first_waypoint_after_a_replan_is_not_off_the_path():
    h = Harness()                                # it moved on 3 m while the plan was made
    for k in range(8):
        h.at(0.5 * k, -3.0 + 0.35 * k, 0.0, reached=-1)
    assert h.events == []


def test_coming_closer_to_the_waypoint_counts_as_progress():
    h = Harness()
    h.at(0.0, 2.0, 3.0, reached=1)
    for k in range(1, 12):                       # off to the side, closing in on waypoint 2 (2, 10) slowly
        assert h.at(30.0 * k, 2.5, 3.0 + 0.6 * k, reached=1) == []
    assert h.events == []


def test_time_without_new_statuses_does_not_count():
    h = Harness()
    h.at(0.0, 0.5, 0.0, reached=0)               # window 11 s
    for t in (5.0, 20.0, 60.0):                  # the same status again and again: the link is down
        h.at(t, 0.5, 0.0, reached=0, sent_s=0.0)
    assert h.events == []
    h.at(61.0, 0.5, 0.0, reached=0)              # news again: 0-60 s had none, the window runs from 60 s
    h.at(70.5, 0.5, 0.0, reached=0)
    assert h.events == []
    h.at(71.5, 0.5, 0.0, reached=0)
    assert isinstance(h.events[0], VehicleStalled)


def test_time_while_nobody_is_judged_does_not_count_even_with_news_after_it():
    """Our own link down, then its grace (issue 26): the coordinator does not call check meanwhile
    but pause; the statuses after it are new (sent during the outage), yet the outage is not the
    rover's stall: its window runs from the end of the pause."""
    h = Harness()
    h.at(0.0, 0.5, 0.0, reached=0)               # window 11 s
    for t in (5.0, 10.0, 15.0):
        h.mon.pause(int(t * S))
    h.at(16.0, 0.5, 0.0, reached=0)              # a fresh status, no progress: not stalled yet
    assert h.events == []
    h.at(27.5, 0.5, 0.0, reached=0)              # 11 s of no progress after the pause: stalled
    assert isinstance(h.events[0], VehicleStalled)


def test_windows_are_simulated_seconds():
    h = Harness(time_scale=5.0)                  # 10 s simulated are 2 s of wall clock
    h.at(0.0, 0.5, 0.0, reached=0)
    h.at(1.9, 0.5, 0.0, reached=0)
    assert h.events == []
    h.at(2.3, 0.5, 0.0, reached=0)
    assert isinstance(h.events[0], VehicleStalled)


def test_an_upload_under_way_or_a_finished_mission_is_not_judged():
    h = Harness()
    h.at(0.0, 0.5, 0.0, reached=0, version=2)    # still on the old plan
    h.at(100.0, 0.5, 0.0, reached=0, version=2)
    h.at(100.0, 6.0, 10.0, reached=3, finished=True)
    h.at(500.0, 6.0, 10.0, reached=3, finished=True)
    assert h.events == []


def test_a_failed_skip_is_reported_and_the_rover_given_up_after_the_second_window():
    h = Harness(skip_ok=False)
    h.at(0.0, 0.5, 0.0, reached=0)
    h.at(12.0, 0.5, 0.0, reached=0)
    assert not h.events[1].ok and h.events[1].error.startswith("no reply")
    h.at(40.0, 0.5, 0.0, reached=0)            # second window: 10.1 m to waypoint 2, 35 s
    assert h.lost == []
    h.at(48.0, 0.5, 0.0, reached=0)
    assert len(h.lost) == 1 and not h.mon.stalls[0].recovery_ok


def test_after_max_recoveries_a_stall_is_given_up_at_once():
    h = Harness(max_recoveries=0)
    h.at(0.0, 0.5, 0.0, reached=0)
    assert h.at(12.0, 0.5, 0.0, reached=0) == [("loss", "ugv1")]
    assert h.kinds() == ["VehicleStalled"] and h.skips == []


def test_disabled_monitor_judges_nothing():
    h = Harness(enabled=False)
    h.at(0.0, 0.5, 0.0, reached=0)
    h.at(500.0, 0.5, 0.0, reached=0)
    assert h.events == []


def test_bad_config_names_the_value():
    with pytest.raises(ValueError, match="min_window_s"):
        ProgressConfig(min_window_s=0)
