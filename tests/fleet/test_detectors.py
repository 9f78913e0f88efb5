"""fleet.detectors: the dropout detector, the progress monitor and the battery reserve answer one
protocol alike, each finding a Loss not yet declared; the coordinator's run on mock rovers with a
detector's loss: tests/fleet/test_battery.py (battery), tests/app/test_progress.py (stalled)."""

from __future__ import annotations

from fleet.battery import BatteryConfig, BatteryWatch
from fleet.detectors import FailureDetector, FleetView
from fleet.dropout import DropoutDetector, Loss
from fleet.progress import Observation, ProgressConfig, ProgressMonitor
from fleet.records import Assignment, VehicleStatus
from fleet.variants import GIVEN_UP, Cause

S = 1_000_000_000


def _status(x: float, pct: float | None = None, t_s: float = 0.0) -> VehicleStatus:
    return VehicleStatus(vehicle="ugv1", sysid=1, time_ns=int(t_s * S), x_m=x, y_m=0.0, waypoint_reached=0,
                         plan_version=1, battery_remaining_pct=pct)


def _view(st: VehicleStatus, judging: bool = True) -> FleetView:
    return FleetView({"ugv1": Observation(st, Assignment.of_route("ugv1", 1, [(0, 0), (10, 0)]))}, judging)


def test_each_detector_finds_losses_alike_and_declares_none():
    dropout = DropoutDetector(["ugv1"], status_timeout_s=1.0)
    dropout.status_seen("ugv1", 0)
    progress = ProgressMonitor(ProgressConfig(max_recoveries=0), speed_m_s=1.0, clearance_m=0.2, robot_radius_m=0.1,
                               time_scale=1.0, emit=lambda e: None, skip=lambda *a: (True, ""))
    battery = BatteryWatch(BatteryConfig(reserve_pct=10.0, safety=1.0, detour=1.0))
    detectors: list[FailureDetector] = [dropout, progress, battery]
    for d in detectors:
        assert d.find(0, _view(_status(0.0, 100.0))) == []
    silent, = dropout.find(2 * S, FleetView())
    assert silent == Loss("ugv1", Cause.SILENCE, 2 * S, "no status for 2.00 s") and not dropout.is_lost("ugv1")
    assert dropout.declare("ugv1", silent.cause, silent.detected_ns, silent.detail, immediate=True) is not None
    assert dropout.find(3 * S, FleetView()) == []                             # declared: found once
    stalled, = progress.find(60 * S, _view(_status(0.0, t_s=60.0)))           # no metre in a minute
    assert stalled.vehicle == "ugv1" and stalled.cause is Cause.STALLED and stalled.detected_ns == 60 * S
    low, = battery.find(7, _view(_status(0.0, 5.0)))
    assert low.cause is Cause.BATTERY and low.detected_ns == 7 and low.detail.startswith("battery 5 % <= reserve")


def test_rovers_are_not_judged_while_our_link_is_down_and_that_time_does_not_count():
    progress = ProgressMonitor(ProgressConfig(), speed_m_s=1.0, clearance_m=0.2, robot_radius_m=0.1,
                               time_scale=1.0, emit=lambda e: None, skip=lambda *a: (True, ""))
    assert progress.find(0, _view(_status(0.0))) == []
    assert progress.find(60 * S, _view(_status(0.0, t_s=60.0), judging=False)) == []   # paused a minute
    assert progress.find(int(60.5 * S), _view(_status(0.0, t_s=60.5))) == [] and progress.stalls == []


def test_what_the_coordinator_makes_of_a_cause_is_on_its_member():
    assert GIVEN_UP == {c for c in Cause if c.given_up} == {Cause.STALLED, Cause.HOME, Cause.BATTERY}
    assert [c for c in Cause if c.sends_home] == [Cause.BATTERY]
    assert Cause.LIVELINESS.detail == "liveliness token gone" and Cause("battery").detail == "battery reserve reached"
