"""What ``mtusp status`` shows (mtusp.app.fleetview.FleetView), fed status, plan, event, liveliness
and roster payloads by hand: progress against the plan, stale and lost rovers, waits. The viewer on
real Zenoh keys: tests/app/test_status.py, whose status records these tests share."""

from __future__ import annotations

import json
import time

from mtusp.app.fleetview import FleetView
from tests.app.test_status import _status


def test_view_table_shows_progress_against_the_current_plan():
    view = FleetView()
    view.on_status(_status("ugv1").to_json())
    view.on_plan(json.dumps({"version": 2, "reason": "dropout",
                             "plan": {"vehicles": [{"id": "ugv1", "waypoints": [[0, 0]] * 10}]}}).encode())
    view.on_alive("ugv1", True)
    view.on_alive("ugv2", False)
    lines = view.table(stale_after_s=2.0)
    row = next(line for line in lines if line.startswith("ugv1"))
    assert "AUTO" in row and "yes" in row and "87 %" in row and "4/10" in row and "up" in row
    assert "STALE" not in row
    lost = next(line for line in lines if line.startswith("ugv2"))
    assert "never" in lost and "lost" in lost
    assert lines[-1].startswith("plan v2")
    stale = view.table(stale_after_s=2.0, now=time.monotonic() + 5)
    assert "STALE" in next(line for line in stale if line.startswith("ugv1"))


def test_a_held_rover_is_shown_held_not_stalled_and_a_release_clears_it():
    from fleet.events import VehicleHeld, VehicleReleased, VehicleStalled

    view = FleetView()
    view.on_status(_status("ugv1").to_json())
    view.on_status(_status("ugv2").to_json())
    view.on_event(VehicleHeld(vehicle="ugv1", blocker="ugv2", detail="for ugv2").to_json())
    view.on_event(VehicleStalled(vehicle="ugv2", reason="no_progress", detail="-", version=2, waypoint=3).to_json())
    rows = {line.split()[0]: line for line in view.table(stale_after_s=2.0)[1:3]}
    assert "HELD for ugv2" in rows["ugv1"] and "STALLED" not in rows["ugv1"]
    assert "STALLED" in rows["ugv2"] and "HELD" not in rows["ugv2"]
    view.on_event(VehicleReleased(vehicle="ugv1", held_s=1.0).to_json())
    row = next(line for line in view.table(stale_after_s=2.0) if line.startswith("ugv1"))
    assert "HELD" not in row and " ok " in row
    view.on_status(_status("ugv1", held=True).to_json())   # the bridge's word alone (a viewer started late)
    row = next(line for line in view.table(stale_after_s=2.0) if line.startswith("ugv1"))
    assert "HELD" in row


def test_bad_payloads_are_ignored():
    view = FleetView()
    view.on_status(b"not json")
    view.on_plan(b"{}")
    view.on_event(b"[1, 2]")
    assert view.rows == {} and view.plan_lengths == {}


def test_view_roster_and_events_keep_lost_rovers():
    from fleet.events import VehicleLost, VehicleReadmitted
    from fleet.roster import Roster

    roster = Roster()
    roster.on_status(_status("ugv1"))
    roster.on_event(VehicleLost(vehicle="ugv2", cause="heartbeat", time_ns=1_700_000_000_000_000_000))
    view = FleetView()
    view.on_roster(roster.to_json())
    lines = view.table(stale_after_s=2.0)
    assert "LOST" in next(line for line in lines if line.startswith("ugv2"))
    assert "ok" in next(line for line in lines if line.startswith("ugv1")).split()
    view.on_event(VehicleReadmitted(vehicle="ugv2", lost_cause="heartbeat", away_s=1.0, x_m=0, y_m=0).to_json())
    assert not any("LOST" in line for line in view.table(2.0) if line.startswith("ugv2"))
    view.on_event(VehicleLost(vehicle="ugv1", cause="heartbeat").to_json())
    assert "LOST" in next(line for line in view.table(2.0) if line.startswith("ugv1"))


def test_a_frozen_autopilot_shows_stale_autopilot_while_its_bridge_is_fresh():
    view = FleetView()
    now = time.monotonic()
    view.on_status(_status("ugv1", heartbeat_fresh=False, heartbeat_age_s=6.0).to_json(), heard_s=now)
    row = next(line for line in view.table(stale_after_s=2.0, now=now + 0.5) if line.startswith("ugv1"))
    assert "STALE autopilot" in row and " ok " not in row
