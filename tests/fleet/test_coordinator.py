"""fleet.coordinator: the loop's wiring, its deadline and its decisions between updates."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.records import Assignment, VehicleStatus
from fleet.seen import SeenTracker
from fleet.variants import Outcome
from fleet.zconfig import ZenohSettings, loopback_endpoint
from mtusp.area import Area


def test_vehicle_ids_must_be_valid_non_empty_and_distinct():
    area = Area(np.ones((6, 6), dtype=bool), resolution=1.0, name="square")
    cfg = CoordinatorConfig(sensor_range_m=2.0)
    zenoh = ZenohSettings(mode="client", connect=("tcp/127.0.0.1:9",))
    for ids in ((), ("ugv1", "ugv1")):
        with pytest.raises(ValueError, match="non-empty and distinct"):
            Coordinator(area, ids, cfg, zenoh)
    with pytest.raises(ValueError):
        Coordinator(area, ("ugv 1",), cfg, zenoh)
    c = Coordinator(area, ("ugv1", "ugv2"), cfg, zenoh)
    assert c.vehicle_ids == ("ugv1", "ugv2") and c.detector.vehicles == ("ugv1", "ugv2")
    assert c.version == 0 and c.plans == [] and c.tracker is None


def test_without_a_run_timeout_the_newest_plan_sets_the_deadline():
    """run_timeout_s None: three times the newest plan's latest finishing time (its timed makespan,
    holds included), in wall seconds by the time scale, plus 60 s after it was adopted; an explicit
    timeout wins."""
    import mtusp
    from fleet.result import PlanRecord
    from mtusp.vehicle import VehicleModel

    area = Area(np.ones((6, 30), dtype=bool), resolution=1.0, name="strip")
    plan = mtusp.plan(area, [(0.5, 0.5)], 2.0, time_limit_s=2.0, seed=1).plan
    cfg = CoordinatorConfig(sensor_range_m=2.0, run_timeout_s=None, time_scale=4.0,
                            vehicle_model=VehicleModel(speed_m_s=2.0))
    c = Coordinator(area, ("ugv1",), cfg, ZenohSettings(listen=(loopback_endpoint(),)))
    c.plans.append(PlanRecord(version=1, reason="initial", plan=plan, time_ns=0, plan_seconds=0.1))
    c._adopted_ns = 1_000_000_000
    assert plan.makespan_s is not None   # a timed plan: its own times (holds included) set the deadline
    expected_s = 1.0 + 3.0 * plan.makespan_s / 4.0 + 60.0
    assert c._deadline_ns() == pytest.approx(expected_s * 1e9, rel=1e-9)
    fixed = Coordinator(area, ("ugv1",), CoordinatorConfig(sensor_range_m=2.0, run_timeout_s=5.0),
                        ZenohSettings(listen=(loopback_endpoint(),)))
    fixed._start_ns = 0
    assert fixed._deadline_ns() == 5_000_000_000


def test_between_updates_the_loop_tops_up_at_most_max_topups_times_then_ends_incomplete():
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    c = Coordinator(area, ("ugv1",), CoordinatorConfig(sensor_range_m=3.0, max_topups=1),
                    ZenohSettings(mode="client", connect=("tcp/127.0.0.1:9",)))
    c.tracker = SeenTracker(area, 3.0, np.zeros_like(area.free))   # nothing left to see: a replan plans nothing
    c._topups = 0
    assert c._act([]) == ([], "")                     # nobody holds a mission yet: nothing to do
    c._vehicles["ugv1"].assignment = Assignment.of_route("ugv1", 1, [(0.5, 0.5), (3.5, 0.5)])
    c._vehicles["ugv1"].status = VehicleStatus(vehicle="ugv1", sysid=1, time_ns=0, x_m=3.5, y_m=0.5,
                                               plan_version=1, mission_finished=True, waypoint_reached=1)
    c._readmitted = ["ugv1"]
    assert c._act([]) == ([], "") and c._readmitted == [] and c._topups == 0   # the re-admission's replan first
    assert c._act([]) == ([], "") and c._topups == 1   # every mission done: one top-up
    assert c._act([]) == ([], Outcome.INCOMPLETE)      # max_topups reached
