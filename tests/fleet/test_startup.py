"""fleet.startup: while the fleet comes up, the coordinator says what it is still waiting for, and why."""

from __future__ import annotations

import threading
import time

import numpy as np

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
