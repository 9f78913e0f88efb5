"""The parts of taking a run back (fleet.takeback) that stand alone: which rover counts as driving,
the points of what is left of a route, and which bridges still publish (real Zenoh sessions). The
whole take-back, with mock rovers and a SIGKILLed coordinator, is tests/app/test_resume.py."""

from __future__ import annotations

import threading
import time

import numpy as np

from fleet import keys
from fleet.records import Assignment, VehicleStatus
from fleet.takeback import along, bridges_heard, driving, remaining_points
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


def _status(**kw) -> VehicleStatus:
    return VehicleStatus(vehicle="ugv1", sysid=1, time_ns=0, **kw)


def test_driving_is_auto_or_a_mission_held_or_finished_never_hold_or_rtl():
    assert driving(_status(mode="AUTO")) and driving(_status(mode="MISSION"))     # ArduPilot, PX4
    assert driving(_status(mode="HOLD", held=True))             # held by live separation: it drives on
    assert driving(_status(mode="HOLD", mission_finished=True))
    assert not driving(_status(mode="HOLD")) and not driving(_status(mode="RTL"))
    assert not driving(_status(mode="AUTOTUNE")) and not driving(_status(mode=""))


def test_along_keeps_every_vertex_and_no_step_longer_than_asked():
    pts = along([(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)], 0.5)
    assert tuple(pts[0]) == (0.0, 0.0) and tuple(pts[-1]) == (3.0, 4.0)
    assert any(np.allclose(p, (3.0, 0.0)) for p in pts)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert steps.max() <= 0.5 + 1e-9 and len(pts) == 1 + 6 + 8


def test_remaining_points_start_where_the_rover_stands_and_skip_what_it_reached():
    route = Assignment.of_route("ugv1", 1, [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]).route
    pts = remaining_points(route, 1, (10.0, 2.0), 1.0)     # waypoint 1 reached, on the way to 2
    assert tuple(pts[0]) == (10.0, 2.0) and tuple(pts[-1]) == (0.0, 10.0)
    assert not any(p[1] < 2.0 for p in pts)                # nothing of the legs already driven
    assert len(remaining_points(route, 3, (0.0, 10.0), 1.0)) == 1   # finished: where it stands


def test_bridges_heard_names_those_publishing_and_waits_no_longer_than_told():
    endpoint = loopback_endpoint()
    coordinator = open_session(ZenohSettings(listen=(endpoint,)))
    bridge = open_session(ZenohSettings(connect=(endpoint,)))
    stop = threading.Event()
    try:
        def publish():
            while not stop.wait(0.1):
                bridge.put(keys.status("ugv1"), _status(mode="AUTO").to_json())
        threading.Thread(target=publish, daemon=True).start()
        t0 = time.monotonic()
        assert bridges_heard(coordinator, ["ugv1"], timeout_s=5.0) == {"ugv1"}
        assert time.monotonic() - t0 < 4.0                  # all heard: no waiting out the timeout
        t0 = time.monotonic()
        assert bridges_heard(coordinator, ["ugv1", "ugv2"], timeout_s=1.0) == {"ugv1"}
        assert 0.9 <= time.monotonic() - t0 < 3.0
    finally:
        stop.set()
        bridge.close()
        coordinator.close()


def test_the_plan_a_rover_holds_counts_until_a_later_plan_gives_it_another_route():
    """A back-off route of one rover (a plan of its own that copies the others' routes) leaves the
    others' missions current; a replan without a rover, or with another route for it, does not."""
    from types import SimpleNamespace

    from fleet.resume import LoggedPlan, ResumePoint
    from fleet.takeback import TakeBack
    from fleet.replan import routes_plan
    from mtusp.vehicle import VehicleModel

    def plan(routes):
        return routes_plan({v: Assignment.of_route(v, 1, wps) for v, wps in routes.items()}, sensor_range_m=8.0,
                           alpha=1.0, vehicle=VehicleModel(), seed=1, method="test")
    a, b = [(0.5, 0.5), (10.5, 0.5)], [(3.5, 0.5), (3.5, 20.5)]
    plans = (LoggedPlan(1, "initial", plan({"ugv1": a, "ugv2": b}), 1),
             LoggedPlan(2, "deadlock", plan({"ugv1": [(0.5, 0.5), (0.5, 3.5)], "ugv2": b}), 2),
             LoggedPlan(3, "dropout", plan({"ugv2": [(3.5, 5.5), (9.5, 9.5)]}), 3))
    me = SimpleNamespace(resume_point=ResumePoint(log_path="x", plans=plans[:2], tracks_m={}, reached_m=()))
    held = lambda v, version: TakeBack._held_plan(me, v, version)   # noqa: E731
    assert held("ugv2", 1).version == 1          # its route in v2 is the same: v1's mission is current
    assert held("ugv1", 1) is None and held("ugv1", 2).version == 2
    assert held("ugv1", 7) is None and held("ugv1", 0) is None
    me.resume_point = ResumePoint(log_path="x", plans=plans, tracks_m={}, reached_m=())
    assert held("ugv1", 2) is None and held("ugv2", 1) is None and held("ugv2", 3).version == 3
