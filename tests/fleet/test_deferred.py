"""Assignments that failed for the coordinator's own trouble (issue 26): deferred, not counted,
sent again once the link is back and the rover's bridge is heard; and the run waits for lost
rovers while they could still come back."""

from __future__ import annotations

import threading
import time

import pytest

import mtusp
from fleet.deferred import DeferredAssignments
from fleet.dropout import DropoutDetector, Loss
from fleet.events import AssignmentDeferred, AssignmentHeld, LinkChanged, PlanMade
from fleet.readmit import ReadmitWatch
from fleet.router import RouterProcess
from fleet.zconfig import ZenohSettings, free_tcp_port, loopback_endpoint

S = 1_000_000_000


def test_a_deferral_waits_for_the_link_and_the_bridge_and_is_sent_again_at_most_so_often():
    d = DeferredAssignments(retry_after_s=0.5)
    d.defer("ugv1", 1, "no reply (bridge gone?)", 10 * S)
    d.defer("ugv2", 1, "no reply (bridge gone?)", 10 * S)
    args = dict(alive=("ugv1", "ugv2"), judging=False)
    assert d.due(11 * S, online=False, present=("ugv1", "ugv2"), **args) == []   # our link is still down
    assert d.due(int(10.2 * S), online=True, present=("ugv1",), **args) == []     # too soon after the failure
    assert d.due(11 * S, online=True, present=("ugv1",), **args) == ["ugv1"]     # ugv2's bridge not back yet
    assert d.due(12 * S, online=True, present=(), alive=("ugv1", "ugv2"), judging=True) == ["ugv1", "ugv2"]
    d.settled(["ugv1"])
    assert d.vehicles == ("ugv2",)
    assert d.due(13 * S, online=True, present=("ugv2",), alive=("ugv1",), judging=True) == []  # ugv2 lost since
    assert not d and [x.vehicle for x in d.history] == ["ugv1", "ugv2"]


def test_a_failure_is_excused_when_our_link_was_in_trouble_at_any_time_of_its_span():
    d = DropoutDetector(["a"], status_timeout_s=1.0, settle_s=0.15, grace_s=5.0)
    assert not d.excused(0, 1 * S)
    d.link_down(2 * S)
    assert d.excused(0, 1 * S)                 # down now: nothing is judged
    d.link_up(4 * S)
    assert d.excused(int(3.5 * S), int(3.6 * S))  # during the outage
    assert d.excused(int(1.9 * S), int(1.95 * S))  # within the settle time before it went
    assert d.excused(8 * S, int(8.5 * S))      # within the grace after it returned
    assert not d.excused(int(9.1 * S), 10 * S)  # after the grace
    assert not d.excused(0, int(1.8 * S))      # well before
    assert d.excused(0, 20 * S)                # a round that spanned it
    assert d.back_since_ns() == 4 * S


def test_only_lost_rovers_that_may_be_taken_back_are_waited_for():
    w = ReadmitWatch(confirm_s=0.0, max_per_vehicle=1)
    lost = {"a": Loss("a", "liveliness", 1), "b": Loss("b", "stalled", 1), "c": Loss("c", "assignment", 1)}
    assert w.may_return(lost) == ("a", "c")   # a stalled rover was heard all along: given up
    w.readmitted("c")
    assert w.may_return(lost) == ("a",)       # no re-admission left for c


def test_assignments_sent_while_our_router_is_down_are_deferred_and_held_when_it_returns(tmp_path):
    """The issue's first fault: the router goes just as plan v1 is made, so every assignment fails
    for the coordinator's own link. Nobody is lost; the assignments go again once the router is
    back, the rovers drive plan v1 and the run ends complete."""
    from tests.app.test_routers import routed_fleet

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    endpoint = loopback_endpoint(free_tcp_port())
    zenoh = ZenohSettings(mode="client", connect=(endpoint,), listen=())
    with RouterProcess((endpoint,)) as router:
        with routed_fleet(area, tmp_path, zenoh, scale=8.0) as (survey, events):
            restarted = threading.Event()

            def back():
                time.sleep(3.0)
                router.start()
                restarted.set()

            def on_event(ev):
                if isinstance(ev, PlanMade) and ev.version == 1:
                    router.kill()  # before a single assignment is sent
                    threading.Thread(target=back, daemon=True).start()
            survey.coordinator.bus.subscribe(on_event)
            result = survey.run()
            assert restarted.wait(10)
    assert result.outcome == "complete", result.message
    assert result.coverage == 1.0 and result.losses == () and len(result.plans) == 1
    deferred = {e.vehicle for e in events if isinstance(e, AssignmentDeferred)}
    assert deferred == {"ugv1", "ugv2"}
    assert {e.vehicle for e in events if isinstance(e, AssignmentHeld) and e.version == 1} == {"ugv1", "ugv2"}
    assert [e.online for e in events if isinstance(e, LinkChanged)] == [True, False, True]


def test_the_time_our_link_was_down_is_counted_between_two_instants():
    d = DropoutDetector(["a"], status_timeout_s=1.0)
    d.link_down(2 * S)
    d.link_up(5 * S)
    d.link_down(8 * S)
    assert d.down_s_between(0, 10 * S) == pytest.approx(5.0)   # 3 s, and 2 s of the outage still on
    assert d.down_s_between(3 * S, 4 * S) == pytest.approx(1.0)
    assert d.down_s_between(5 * S, 8 * S) == 0.0
