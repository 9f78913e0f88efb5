"""mission_io.errors: one line naming the vehicle, the step, the result and what the mission is now."""

import pytest

from mission_io.errors import (LinkError, MissionError, MissionFileError, MissionInputError, MissionIOError,
                               MissionTimeoutError, NoHeartbeatError, UploadInterrupted)


def test_a_mission_error_says_what_the_vehicle_holds_after_an_upload():
    err = MissionError("ugv1", "upload", "MAV_MISSION_DENIED", mission_state="cleared", detail="item 3")
    assert str(err) == ("ugv1: upload failed: MAV_MISSION_DENIED (item 3); the vehicle's mission was cleared, "
                        "re-upload it")
    assert "now unknown" in str(MissionError("ugv1", "verify", "read-back differs"))
    assert str(MissionError("ugv1", "arm", "MAV_RESULT_DENIED", mission_state="unchanged")) == \
        "ugv1: arm failed: MAV_RESULT_DENIED"


def test_the_error_types_are_what_callers_catch():
    assert issubclass(MissionTimeoutError, TimeoutError) and issubclass(MissionTimeoutError, MissionError)
    assert issubclass(MissionFileError, MissionInputError) and issubclass(MissionInputError, ValueError)
    assert issubclass(NoHeartbeatError, LinkError) and issubclass(LinkError, MissionIOError)
    with pytest.raises(KeyboardInterrupt):
        raise UploadInterrupted(2, "upload interrupted", {"ugv1": "cleared"})
    exc = UploadInterrupted(15, "s", {"ugv1": "unchanged"})
    assert exc.args[0] == 15 and exc.states == {"ugv1": "unchanged"} and exc.outcomes == {}


def test_the_mission_state_is_an_enum_equal_to_its_old_string():
    from mission_io.errors import MissionState

    err = MissionError("ugv1", "upload", "MAV_MISSION_DENIED", mission_state="cleared")
    assert err.mission_state is MissionState.CLEARED and err.mission_state == "cleared"
    assert MissionError("ugv1", "verify", "x").mission_state is MissionState.UNKNOWN
    with pytest.raises(MissionInputError, match="mission state 'gone' is not one of unchanged, cleared, unknown"):
        MissionError("ugv1", "upload", "x", mission_state="gone")
