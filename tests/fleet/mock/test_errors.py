"""The mock's errors: every one a MockRoverError (the CLI's one line); a bad setting also a ValueError naming it."""

from __future__ import annotations

import pytest

from fleet.mock import MockSpecError, RoverSpec
from fleet.mock.errors import MockRoverError, MockSpawnError


def test_the_tree():
    assert issubclass(MockSpecError, MockRoverError) and issubclass(MockSpecError, ValueError)
    assert issubclass(MockSpawnError, MockRoverError) and issubclass(MockRoverError, RuntimeError)
    assert not issubclass(MockSpawnError, ValueError)


def test_a_bad_spec_is_one_line_naming_the_field():
    with pytest.raises(MockSpecError, match="time_scale") as info:
        RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0, time_scale=0.0)
    assert "\n" not in str(info.value)
