"""The coordinator's roster: last statuses and lost marks, as a late viewer reads them."""

import json
import time

from fleet.events import VehicleLost, VehicleReadmitted
from fleet.records import VehicleStatus
from fleet.roster import LostMark, Roster


def test_roster_keeps_last_status_and_lost_marks_until_readmitted():
    roster = Roster()
    roster.on_status(VehicleStatus(vehicle="ugv1", sysid=1, time_ns=time.time_ns(), x_m=1.0, y_m=2.0))
    roster.on_status(VehicleStatus(vehicle="ugv1", sysid=1, time_ns=time.time_ns(), x_m=3.0, y_m=4.0))
    roster.on_event(VehicleLost(vehicle="ugv1", cause="heartbeat", detail="autopilot silent", time_ns=123))
    roster.on_event(VehicleLost(vehicle="ugv9", cause="liveliness", time_ns=456))
    data = json.loads(roster.to_json())["vehicles"]
    assert data["ugv1"]["status"]["x_m"] == 3.0
    assert data["ugv1"]["lost"] == {"since_ns": 123, "cause": "heartbeat", "detail": "autopilot silent"}
    assert data["ugv9"]["status"] is None and LostMark.from_dict(data["ugv9"]["lost"]).since_ns == 456
    roster.on_event(VehicleReadmitted(vehicle="ugv1", lost_cause="heartbeat", away_s=3.0, x_m=3.0, y_m=4.0))
    assert set(roster.lost()) == {"ugv9"} and LostMark.from_dict({"since_ns": "x"}) is None
