"""fleet.variants: each variant equals its old string, and an unknown value is refused where it enters."""

import json

import pytest

from fleet.dropout import DropoutDetector, Loss
from fleet.commands import HoldAction
from fleet.errors import RecordError
from fleet.events import DeadlockBroken, Finished, VehicleLost, VehicleReadmitted, event_from_json
from fleet.operator import OperatorAction
from fleet.progress import StallRecord
from fleet.readmit import Readmission
from fleet.variants import GIVEN_UP, NETWORK_CAUSES, Cause, DeadlockAction, Outcome, PlanReason, Signal, StallOutcome, StallReason


def test_members_equal_their_strings_and_dump_as_them():
    assert Cause.SILENCE == "silence" and Outcome.NO_VEHICLE_LEFT == "no_vehicle_left"
    assert json.dumps({"c": Cause.HOME, "o": Outcome.COMPLETE}) == '{"c": "home", "o": "complete"}'
    assert f"{StallReason.OFF_PATH}" == "off_path" and str(PlanReason.TOPUP) == "topup"
    assert f"{HoldAction.RESUME}" == "resume" and f"{OperatorAction.PAUSE}" == "pause"   # logs name the value
    assert set(DropoutDetector.CAUSES) == {"liveliness", "silence", "heartbeat", "assignment", "stalled",
                                           "collision", "home", "battery"}
    assert NETWORK_CAUSES == {"liveliness", "silence"} and GIVEN_UP == {"stalled", "home", "battery"}
    assert {s.value for s in Signal}.isdisjoint({c.value for c in Cause})  # one queue, no name means two things


@pytest.mark.parametrize("variant, what", [(Cause, "loss cause"), (Outcome, "run outcome"),
                                           (StallReason, "stall reason"), (StallOutcome, "stall outcome"),
                                           (PlanReason, "plan reason"), (Signal, "loop signal"),
                                           (DeadlockAction, "deadlock action")])
def test_an_unknown_value_is_one_line_naming_the_known_ones(variant, what):
    with pytest.raises(RecordError) as info:
        variant("lightning")
    text = str(info.value)
    assert text.startswith(f"{what} 'lightning' not understood") and "\n" not in text
    assert all(m.value in text for m in variant)


def test_records_take_the_member_and_refuse_an_unknown_cause():
    assert Loss("a", "silence", 1).cause is Cause.SILENCE
    assert Readmission(vehicle="a", lost_cause="heartbeat", lost_ns=0, heard_ns=1, readmitted_ns=2, x_m=0.0,
                       y_m=0.0).lost_cause is Cause.HEARTBEAT
    with pytest.raises(RecordError, match="loss cause 'gone'"):
        Loss("a", "gone", 1)
    rec = StallRecord(vehicle="a", version=1, reason="no_progress", detail="-", waypoint=2, t_s=1.0)
    assert rec.reason is StallReason.NO_PROGRESS and rec.outcome is StallOutcome.OPEN
    with pytest.raises(RecordError, match="stall outcome"):
        StallRecord(vehicle="a", version=1, reason="no_progress", detail="-", waypoint=2, t_s=1.0, outcome="won")


def test_events_read_back_from_json_hold_members_and_refuse_unknown_values():
    back = event_from_json(VehicleLost(vehicle="ugv1", cause="heartbeat", time_ns=3).to_json())
    assert back.cause is Cause.HEARTBEAT
    assert event_from_json(Finished(outcome="aborted", coverage=0.5, unseen_cells=2, unreachable_cells=0,
                                    time_ns=4).to_json()).outcome is Outcome.ABORTED
    lost = json.loads(VehicleLost(vehicle="ugv1", cause="silence", time_ns=3).to_json())
    with pytest.raises(RecordError, match="loss cause 'eaten'"):
        event_from_json({**lost, "cause": "eaten"})
    with pytest.raises(RecordError, match="run outcome 'won'"):
        event_from_json({"kind": "finished", "time_ns": 1, "outcome": "won", "coverage": 1.0, "unseen_cells": 0,
                         "unreachable_cells": 0})
    assert event_from_json(DeadlockBroken(vehicles=("a", "b"), moved="a", other="b", action="back_off",
                                          time_ns=5).to_json()).action is DeadlockAction.BACK_OFF
    with pytest.raises(RecordError, match="loss cause"):
        VehicleReadmitted(vehicle="a", lost_cause="x", away_s=1.0, x_m=0.0, y_m=0.0)
