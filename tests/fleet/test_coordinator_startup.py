"""While the fleet comes up, the coordinator says what it is still waiting for, and why."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fleet import keys
from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.events import FleetUp, VehicleLost, Waiting
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mtusp.area import Area


def test_waiting_names_the_missing_vehicle_and_why_then_it_never_came_up():
    endpoint = loopback_endpoint()
    events, up = [], threading.Event()

    def on_event(ev):
        events.append(ev)
        if isinstance(ev, FleetUp):
            up.set()

    config = CoordinatorConfig(sensor_range_m=5.0, plan_seconds=0.5, replan_seconds=0.5, seed=1,
                               startup_timeout_s=7.0, run_timeout_s=30.0)
    coordinator = Coordinator(Area(np.ones((6, 6), dtype=bool), resolution=1.0, name="square"), ("ugv1", "ugv2"),
                              config, ZenohSettings(listen=(endpoint,)), on_event=on_event)
    stop = threading.Event()
    session = None
    try:
        coordinator.open()
        session = open_session(ZenohSettings(connect=(endpoint,)))
        token = session.liveliness().declare_token(keys.alive("ugv1"))

        def publish():  # ugv1's bridge is up and has a position; ugv2's never is
            while not stop.is_set():
                session.put(keys.status("ugv1"), VehicleStatus(vehicle="ugv1", sysid=1, time_ns=time.time_ns(),
                                                                x_m=0.5, y_m=0.5, heartbeat_fresh=True,
                                                                last_heartbeat_ns=time.time_ns()).to_json())
                stop.wait(0.1)

        threading.Thread(target=publish, daemon=True).start()
        runner = threading.Thread(target=coordinator.run, daemon=True)
        runner.start()
        assert up.wait(30), [e.kind for e in events]
        coordinator.stop()
        runner.join(timeout=30)
        token.undeclare()
    finally:
        stop.set()
        coordinator.stop()
        coordinator.close()
        if session is not None:
            session.close()
    waits = [e for e in events if isinstance(e, Waiting) and e.missing]
    assert waits, [e.kind for e in events]
    assert all(e.missing == ("ugv2",) and e.why[0].startswith("its bridge is not on Zenoh") for e in waits)
    assert waits[-1].timeout_s == 7.0 and 0 < waits[-1].waited_s < 7.0
    lost = [e for e in events if isinstance(e, VehicleLost)]
    assert lost and lost[0].vehicle == "ugv2" and "never came up" in lost[0].detail, lost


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
