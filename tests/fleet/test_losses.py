"""fleet.losses: the loop's signals become losses once per vehicle, and the run waits for lost rovers
only while they could still come back."""

from __future__ import annotations

import mtusp
from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.events import VehicleLost
from fleet.seen import SeenTracker
from fleet.variants import Cause, Signal
from fleet.zconfig import ZenohSettings

S = 1_000_000_000


def _offline_coordinator(**overrides):
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    cfg = CoordinatorConfig(sensor_range_m=3.0, reconnect_grace_s=5.0, readmit_after_s=1.0, **overrides)
    c = Coordinator(area, ["ugv1", "ugv2"], cfg, ZenohSettings(mode="client", connect=("tcp/127.0.0.1:9",)))
    c.tracker = SeenTracker(area, 3.0, area.free.copy())
    return c


def test_no_vehicle_left_only_once_the_grace_has_passed_with_nobody_back():
    c = _offline_coordinator()
    d = c.detector
    d.declare("ugv1", "assignment", 1 * S, "no reply")
    d.declare("ugv2", "heartbeat", 2 * S, "bridge reports heartbeat lost")
    far = 1000 * S
    assert c._ended(3 * S, far) == ""               # within 6 s of the last loss
    d.link_down(4 * S)
    assert c._ended(60 * S, far) == ""              # our own link down: nobody is given up
    d.link_up(70 * S)
    assert c._ended(int(75.9 * S), far) == ""       # 5 s grace + 1 s to confirm a return, from the link's return
    assert c._ended(int(76.1 * S), far) == "no_vehicle_left"
    result = c._finish("no_vehicle_left")
    assert "none was heard again within 6.0 s" in result.message, result.message


def test_no_vehicle_left_at_once_when_none_could_come_back():
    c = _offline_coordinator(max_readmissions=0)
    c.detector.declare("ugv1", "heartbeat", 1 * S)
    c.detector.declare("ugv2", "heartbeat", 1 * S)
    assert c._ended(int(1.1 * S), 1000 * S) == "no_vehicle_left"
    assert "heard again" not in c._finish("no_vehicle_left").message




def test_queued_signals_become_losses_once_each_and_the_others_set_the_loops_flags():
    c = _offline_coordinator()
    events = []
    c.bus.subscribe(events.append)
    c._signals.put((Cause.HEARTBEAT, "ugv1", 1 * S))
    c._signals.put((Cause.HEARTBEAT, "ugv1", 2 * S))      # a late repeat: ignored, no second loss
    c._signals.put((Signal.AREAS, "a1", 2 * S))
    c._signals.put((Signal.ABORT, "", 2 * S))
    c._signals.put((Cause.HOME, "ugv2", 3 * S))
    losses = c._drain_signals(timeout=0.0)
    assert [(l.vehicle, l.cause, l.detected_ns) for l in losses] == [("ugv1", "heartbeat", 1 * S),
                                                                     ("ugv2", "home", 3 * S)]
    assert losses[0].detail == "bridge reports heartbeat lost" and "operator" in losses[1].detail
    assert c._areas_changed and c.detector.ignored == [("ugv1", "heartbeat")]
    assert [(e.vehicle, e.cause) for e in events if isinstance(e, VehicleLost)] == [("ugv1", "heartbeat"),
                                                                                    ("ugv2", "home")]
    assert c._drain_signals(timeout=0.0) == []             # the queue is empty now
    assert c._may_come_back(8 * S)          # ugv1 (not ugv2: sent home) may, within 5 + 1 s of the last loss
    assert not c._may_come_back(10 * S)
