"""The line the run prints for each fleet event: the texts the operator reads, and none for the rest."""

from __future__ import annotations

from fleet import events as e
from fleet.variants import Cause, Outcome, PlanReason
from mtusp.app.demoevent import FaultInjected
from mtusp.app.eventlines import event_line


def test_plan_and_assignment_lines():
    assert event_line(e.PlanMade(version=2, reason=PlanReason.DROPOUT, vehicles=("ugv1", "ugv3"), plan_s=0.456,
                                 makespan=41.25)) == "plan v2 (dropout) for ugv1, ugv3 in 0.46 s, makespan 41.2 m"
    assert event_line(e.PlanMade(version=1, reason=PlanReason.INITIAL, vehicles=("ugv1",), plan_s=1.0)) == \
        "plan v1 (initial) for ugv1 in 1.00 s"
    held = event_line(e.AssignmentHeld(vehicle="ugv1", version=2, items=40, upload_ms=812.4))
    assert held == "  ugv1 holds plan v2 (40 items, upload 812 ms)"  # a plan's sub-line: two spaces in
    part = event_line(e.AssignmentHeld(vehicle="ugv1", version=2, items=40, upload_ms=80.0, first_items=10))
    assert part.startswith("  ugv1 holds plan v2 (first 10 of 40 items") and "the rest while it drives" in part


def test_loss_progress_and_end_lines():
    assert event_line(e.VehicleLost(vehicle="ugv2", cause=Cause.LIVELINESS, detail="token gone")) == \
        "ugv2 LOST: liveliness (token gone)"
    assert event_line(e.Progress(coverage=0.5, seen_cells=50, target_cells=100, active=("ugv1",),
                                 elapsed_s=3.0)) == "seen 50.0% (50/100 cells), 1 rover driving"
    assert event_line(e.Finished(outcome=Outcome.COMPLETE, coverage=1.0, unseen_cells=0,
                                 unreachable_cells=0)) == "finished: complete, coverage 100.0%"


def test_the_demos_fault_is_printed():
    assert event_line(FaultInjected(vehicle="ugv2", hang=False)) == "demo: SIGKILL ugv2 (autopilot and bridge)"


def test_an_event_the_run_does_not_print_has_no_line():
    assert event_line(e.ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 2.0, 1.5),))) is None
    assert event_line(object()) is None
