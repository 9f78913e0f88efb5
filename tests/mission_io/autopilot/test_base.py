"""mission_io.autopilot.base: the steps every flavour shares and how a navigation setting is met."""

import pytest

from mission_io.autopilot import autopilot_for
from mission_io.autopilot.base import (MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE, MAV_CMD_MISSION_START,
                                       Mode, NavSetting, Step, drive_steps, set_mode)
from mission_io.errors import MissionInputError
from mission_io.flavour import Flavour

REAL32, INT16 = 9, 4


@pytest.mark.parametrize("flavour", list(Flavour))
def test_every_start_ends_arm_auto_start(flavour):
    autopilot = autopilot_for(flavour)
    ends = drive_steps(autopilot)
    assert [s.command for s in ends] == [MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE, MAV_CMD_MISSION_START]
    assert ends[1] == Step("set AUTO", MAV_CMD_DO_SET_MODE, autopilot.mode_params(Mode.AUTO))
    assert autopilot.start_steps(1)[-3:] == ends
    assert set_mode(autopilot, Mode.RTL).name == "set RTL"


def test_a_setting_is_met_by_its_rule_and_float32_rounding():
    equal = NavSetting(("WP_RADIUS",), 0.3, "r")
    assert equal.satisfied(0.30000001192092896, REAL32) and not equal.satisfied(0.31, REAL32)
    floor = NavSetting(("WP_PIVOT_RATE",), 30, "p", rule="at_least", target=60)
    assert floor.satisfied(45, INT16) and not floor.satisfied(29, INT16) and floor.wanted == 60
    ceiling = NavSetting(("X",), 2.0, "c", rule="at_most")
    assert ceiling.satisfied(1.0, REAL32) and not ceiling.satisfied(2.5, REAL32) and ceiling.wanted == 2.0
    with pytest.raises(MissionInputError, match="rule 'about'"):
        NavSetting(("X",), 1.0, "x", rule="about")
