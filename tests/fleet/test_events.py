"""Typed events and their JSON form (the wire format of mtusp/events and the log's /events)."""

import json

import pytest

from fleet import events as e
from fleet.errors import RecordError

EXAMPLES = [
    e.Waiting(vehicles=("ugv1", "ugv2"), time_ns=1),
    e.FleetUp(vehicles=("ugv1",), missing=("ugv2",), time_ns=2),
    e.PlanMade(version=1, reason="initial", vehicles=("ugv1",), plan_s=1.77, makespan=58.9, time_ns=3),
    e.AssignmentSent(vehicle="ugv1", version=1, waypoints=16, attempt=1, time_ns=4),
    e.AssignmentHeld(vehicle="ugv1", version=1, items=17, upload_ms=43.2, time_ns=5),
    e.AssignmentFailed(vehicle="ugv1", version=1, error="denied", attempt=2, time_ns=6),
    e.AssignmentDeferred(vehicle="ugv1", version=1, error="no reply (bridge gone?)", time_ns=6),
    e.ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 2.0, 1.0), ("WP_RADIUS", 1.0, 0.25)), time_ns=6),
    e.VehicleLost(vehicle="ugv2", cause="liveliness", detail="liveliness token gone", t_s=2.1, time_ns=7),
    e.VehicleCollided(vehicle="ugv2", text="Collision with system 3, centres 0.60 m apart", x_m=4.2, y_m=1.5,
                      t_s=7.8),
    e.VehicleStalled(vehicle="ugv3", reason="no_progress", detail="0.1 m in 12.0 s", version=1, waypoint=4,
                     t_s=20.5, time_ns=11),
    e.RecoveryTried(vehicle="ugv3", action="skip", version=1, from_waypoint=4, to_waypoint=5, ok=True, t_s=20.6,
                    time_ns=12),
    e.StallCleared(vehicle="ugv3", version=1, detail="reached waypoint 5", t_s=25.0, time_ns=13),
    e.VehicleHeld(vehicle="ugv2", blocker="ugv1", gap_m=0.12, in_s=2.5, detail="for ugv1", method="mode",
                  t_s=7.5, time_ns=17),
    e.VehicleReleased(vehicle="ugv2", held_s=2.2, detail="way clear", t_s=9.7, time_ns=18),
    e.DeadlockBroken(vehicles=("ugv1", "ugv2"), moved="ugv2", other="ugv1", action="back_off", version=2,
                     back_off_m=4.5, waited_s=1.5, t_s=12.0, time_ns=19),
    e.ReplanFailed(reason="dropout", error="ValueError: no start", time_ns=8),
    e.Replanned(version=2, reason="dropout", lost=("ugv2",), survivors=("ugv1", "ugv3"), latency_s=0.33,
                plan_s=0.28, unseen_cells=554, failed=(), time_ns=9),
    e.Replanned(version=3, reason="readmit", lost=(), survivors=("ugv1", "ugv2"), latency_s=0.2,
                plan_s=0.2, unseen_cells=100, failed=("ugv2",), held=("ugv1",), readmitted=("ugv2",), time_ns=16),
    e.LinkChanged(online=True, mode="client", listening=(), routers=("1a2b3c4d@tcp/127.0.0.1:7447",),
                  down_s=3.1, grace_s=5.0, t_s=12.0, time_ns=14),
    e.VehicleReadmitted(vehicle="ugv2", lost_cause="heartbeat", away_s=4.2, x_m=3.5, y_m=7.5, t_s=9.0,
                        time_ns=15),
    e.Progress(coverage=0.5, seen_cells=10, target_cells=20, active=("ugv1", "ugv3"), elapsed_s=5.0, time_ns=9),
    e.OperatorCommanded(action="pause", vehicles=("ugv1", "ugv2"), ok=True, message="paused ugv1, ugv2 in 151 ms",
                        latency_s=0.151, time_ns=40),
    e.Finished(outcome="complete", coverage=1.0, unseen_cells=0, unreachable_cells=0,
               message="every reachable free cell has been seen", time_ns=10),
    e.Resumed(log="run-unfinished-20261222-111912.mcap", version=1, kept=("ugv1", "ugv2"), seen_cells=444,
              target_cells=922, taken_back_s=0.2, time_ns=11),
]


@pytest.mark.parametrize("event", EXAMPLES, ids=lambda ev: ev.kind)
def test_every_kind_round_trips_through_its_json(event):
    back = e.event_from_json(event.to_json())
    assert back == event and type(back) is type(event)


def test_the_wire_format_is_kind_time_then_the_fields_in_order():
    ev = e.Replanned(version=2, reason="dropout", lost=("ugv2",), survivors=("ugv1", "ugv3"), latency_s=0.33,
                     plan_s=0.28, unseen_cells=554, time_ns=9)
    assert ev.to_json() == (b'{"kind":"replanned","time_ns":9,"version":2,"reason":"dropout","lost":["ugv2"],'
                            b'"survivors":["ugv1","ugv3"],"latency_s":0.33,"plan_s":0.28,"unseen_cells":554,'
                            b'"failed":[],"held":[],"readmitted":[]}')
    assert list(e.VehicleLost(vehicle="a", cause="silence").payload()) == ["vehicle", "cause", "detail", "t_s"]


def test_every_kind_is_registered_once():
    assert set(e.EVENT_TYPES) == {ev.kind for ev in EXAMPLES}
    assert all(e.EVENT_TYPES[ev.kind] is type(ev) for ev in EXAMPLES)


def test_events_are_frozen_and_keyword_only():
    ev = EXAMPLES[1]
    with pytest.raises(AttributeError):
        ev.vehicles = ()
    with pytest.raises(TypeError):
        e.VehicleLost("ugv1", "silence")


def test_time_defaults_to_now():
    import time

    before = time.time_ns()
    ev = e.Waiting(vehicles=("a",))
    assert before <= ev.time_ns <= time.time_ns()


def test_bad_payloads_are_refused_naming_the_problem():
    with pytest.raises(RecordError, match="not understood"):
        e.event_from_json(b'{"time_ns": 1}')
    with pytest.raises(RecordError, match="'dropout' not understood"):
        e.event_from_json(b'{"kind": "dropout", "time_ns": 1}')
    with pytest.raises(RecordError, match="lost event payload"):
        e.event_from_json(b'{"kind": "lost", "time_ns": 1, "cause": "silence"}')  # no vehicle
    with pytest.raises(RecordError):
        e.event_from_json(b"\xff")


def test_unknown_fields_are_ignored_for_forward_compatibility():
    payload = json.loads(EXAMPLES[6].to_json())
    payload["battery_pct"] = 12
    assert e.event_from_json(json.dumps(payload)) == EXAMPLES[6]
