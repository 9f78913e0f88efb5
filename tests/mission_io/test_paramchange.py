"""mission_io.paramchange: one parameter change, its two JSON forms, and read back from the tuples it replaced."""

import json

import pytest

from mission_io.paramchange import ParamChange


def test_a_change_reads_as_the_tuple_it_replaced_and_writes_both_json_forms():
    c = ParamChange("WP_SPEED", 2.0, 1.5)
    name, old, new = c
    assert (name, old, new) == ("WP_SPEED", 2.0, 1.5) and str(c) == "WP_SPEED 2 -> 1.5"
    assert json.dumps(c.to_list()) == '["WP_SPEED", 2.0, 1.5]'
    assert ParamChange("WP_RADIUS", 1, 0.25, "2026-12-22T05:00:00Z").to_json() == \
        {"name": "WP_RADIUS", "old": 1, "new": 0.25, "t": "2026-12-22T05:00:00Z"}


def test_of_takes_a_change_or_a_json_list_and_refuses_anything_else():
    assert ParamChange.of(["WP_SPEED", 2, "1.5"]) == ParamChange("WP_SPEED", 2.0, 1.5)
    assert ParamChange.of(ParamChange("X", 1.0, 2.0, "t")) == ParamChange("X", 1.0, 2.0)   # the time is the record's
    with pytest.raises(ValueError):
        ParamChange.of(["WP_SPEED", 2.0])
    with pytest.raises(ValueError):
        ParamChange.of(["WP_SPEED", "fast", 1.0])


def test_the_three_paths_hold_the_same_record():
    from fleet.events import ParamsChanged
    from fleet.records import AssignmentReply
    from mission_io.navsettings import ParamChange as NavChange
    from mission_io.paramrecord import RecordedChange

    assert NavChange is ParamChange and RecordedChange is ParamChange
    ev = ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 2, 1.5),))
    assert ev.changes == (ParamChange("WP_SPEED", 2.0, 1.5),) and json.loads(ev.to_json())["changes"] == \
        [["WP_SPEED", 2.0, 1.5]]
    reply = AssignmentReply("ugv1", 1, True, params_changed=ev.changes)
    assert json.loads(reply.to_json())["params_changed"] == [["WP_SPEED", 2.0, 1.5]]
    assert AssignmentReply.from_json(reply.to_json()) == reply
