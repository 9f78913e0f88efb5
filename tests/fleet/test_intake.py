"""fleet.intake: what the fleet reports becomes the coordinator's state and signals for its loop; a
bridge's status that carries a collision fault becomes one ``collision`` event, in the log too, and
the rover is lost by ``collision``: out of the survey."""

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


def test_statuses_and_tokens_of_the_fleet_become_state_and_signals_for_the_loop():
    from fleet.variants import Cause

    c = Coordinator(Area(np.ones((6, 6), dtype=bool), resolution=1.0, name="square"), ("ugv1", "ugv2"),
                    CoordinatorConfig(sensor_range_m=5.0), ZenohSettings(mode="client", connect=("tcp/127.0.0.1:9",)))
    c._on_alive("ugv1", True, 1)
    c._on_status(VehicleStatus(vehicle="ugv1", sysid=1, time_ns=0, x_m=2.5, y_m=1.5, heartbeat_fresh=True), 2)
    c._on_status(VehicleStatus(vehicle="ugv9", sysid=9, time_ns=0, x_m=0.5, y_m=0.5), 2)   # not of this run
    assert c._position("ugv1") == (2.5, 1.5) and set(c._vehicles) == {"ugv1", "ugv2"}
    assert c._why_not_up("ugv2").startswith("its bridge is not on Zenoh")
    c._on_status(VehicleStatus(vehicle="ugv1", sysid=1, time_ns=0, x_m=2.5, y_m=1.5, heartbeat_fresh=False,
                               last_heartbeat_ns=5), 3)
    c._on_alive("ugv2", False, 4)
    queued = []
    while not c._signals.empty():
        queued.append(c._signals.get_nowait())
    assert queued == [(Cause.HEARTBEAT, "ugv1", 3), (Cause.LIVELINESS, "ugv2", 4)]
    assert c._alive == {"ugv1"} and c._snapshots() == []   # live separation sees nobody before the start
