"""A bridge's status that carries a collision fault becomes one ``collision`` event, in the log too,
and the rover is lost by ``collision``: out of the survey."""

from __future__ import annotations

import threading
import time

import numpy as np

from fleet import keys
from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.events import VehicleCollided
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.mcaplog import RunLog, iter_records
from mtusp.area import Area

TEXT = "Collision with system 2, centres 0.60 m apart"


def test_a_status_fault_is_one_collision_event_on_the_bus_and_in_the_log(tmp_path):
    endpoint = loopback_endpoint()
    events, seen = [], threading.Event()

    def on_event(ev):
        if isinstance(ev, VehicleCollided):
            events.append(ev)
            seen.set()

    config = CoordinatorConfig(sensor_range_m=5.0, plan_seconds=0.5, replan_seconds=0.5, seed=1)
    runlog = RunLog(tmp_path / "run.mcap")
    coordinator = Coordinator(Area(np.ones((6, 6), dtype=bool), resolution=1.0, name="square"), ("ugv1",),
                              config, ZenohSettings(listen=(endpoint,)), runlog=runlog, on_event=on_event)
    session = None
    try:
        coordinator.open()
        session = open_session(ZenohSettings(connect=(endpoint,)))
        for k in range(8):                       # the fault appears on the fourth status and stays
            st = VehicleStatus(vehicle="ugv1", sysid=1, time_ns=time.time_ns(), x_m=2.5, y_m=1.5,
                               heartbeat_fresh=True, mode="HOLD", fault=TEXT if k >= 3 else "")
            session.put(keys.status("ugv1"), st.to_json())
            time.sleep(0.05)
        assert seen.wait(10)
        time.sleep(0.5)                          # any duplicate would have come by now
        losses = coordinator._drain_signals(0)   # what the loop does next: the rover is out of the survey
    finally:
        coordinator.close()
        if session is not None:
            session.close()
        runlog.close()
    assert [(l.vehicle, l.cause) for l in losses] == [("ugv1", "collision")]
    assert len(events) == 1 and events[0].vehicle == "ugv1" and events[0].text == TEXT
    assert (events[0].x_m, events[0].y_m) == (2.5, 1.5)
    logged = [r.decoded() for r in iter_records(tmp_path / "run.mcap", ["/events"])]
    assert [(e["kind"], e["vehicle"]) for e in logged] == [("collision", "ugv1"), ("lost", "ugv1")]
    assert logged[0]["text"] == TEXT and logged[1]["cause"] == "collision"
