"""fleet.errors: every fleet error is a FleetError (a RuntimeError the CLI reports in one line); bad
input is also a ValueError, as the library's callers expect."""

from __future__ import annotations

import pytest

from fleet.errors import FleetError, FleetLost, RecordError, ScenarioError, StartRefused
from fleet.records import VehicleStatus


def test_the_tree_and_which_errors_are_bad_input():
    for cls in (ScenarioError, RecordError, FleetLost, StartRefused):
        assert issubclass(cls, FleetError) and issubclass(cls, RuntimeError)
    assert issubclass(ScenarioError, ValueError) and issubclass(RecordError, ValueError)
    assert not issubclass(FleetLost, ValueError) and not issubclass(StartRefused, ValueError)


def test_a_bad_payload_is_one_record_error_line_caught_as_a_fleet_error():
    with pytest.raises(FleetError) as info:
        VehicleStatus.from_json(b"{not json")
    assert isinstance(info.value, RecordError) and "\n" not in str(info.value)
    assert str(info.value).startswith("VehicleStatus payload is not JSON")


def test_a_refused_start_names_the_vehicles():
    exc = StartRefused("ugv2 stands on an obstacle", ("ugv2",))
    assert exc.vehicles == ("ugv2",) and str(exc) == "ugv2 stands on an obstacle"
