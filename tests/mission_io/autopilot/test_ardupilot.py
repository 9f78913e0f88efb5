"""mission_io.autopilot.ardupilot: Rover's modes, start, mission encoding, parameters."""

import math

from mission_io.autopilot.ardupilot import ARDUPILOT, CAR_POS_P
from mission_io.autopilot.base import MAV_CMD_DO_SET_MISSION_CURRENT, Mode
from mission_io.paramvalue import ParamValue
from mtusp.vehicle import VehicleModel

SKID = VehicleModel(steering="skid", robot_radius_m=0.3, clearance_m=0.4, speed_m_s=1.0)
CAR = VehicleModel(steering="car", robot_radius_m=0.3, clearance_m=0.4, turn_radius_m=1.0, speed_m_s=1.5)


def _values(**named) -> dict:
    return {n: ParamValue(n, float(v), 9, -1, 0) for n, v in named.items()}


def test_rover_modes_and_a_start_from_a_given_item():
    assert [ARDUPILOT.mode_params(m) for m in Mode] == [(1.0, 4.0), (1.0, 10.0), (1.0, 11.0)]
    assert ARDUPILOT.in_mode(10, Mode.AUTO) and not ARDUPILOT.in_mode(4, Mode.AUTO)
    steps = ARDUPILOT.start_steps(7)
    assert [s.name for s in steps] == ["set HOLD", "set current item 7", "arm", "set AUTO", "start"]
    assert steps[1].command == MAV_CMD_DO_SET_MISSION_CURRENT and steps[1].params == (7.0,)


def test_a_waypoint_keeps_whole_seconds_and_no_yaw():
    assert ARDUPILOT.waypoint_params(2.6) == (3.0, 0.0)
    assert ARDUPILOT.waypoint_params(1e6) == (65535.0, 0.0)
    assert ARDUPILOT.home_at_seq0 and ARDUPILOT.writes_in_place and ARDUPILOT.reverse


def test_nav_settings_for_skid_and_car_plans():
    skid = {s.names[0]: s for s in ARDUPILOT.nav_settings(SKID, "skid", 0.3)}
    assert skid["WP_SPEED"].names == ("WP_SPEED", "CRUISE_SPEED") and skid["WP_RADIUS"].value == 0.3
    assert "WP_PIVOT_ANGLE" in skid and "PSC_POS_P" not in skid
    car = {s.names[0]: s for s in ARDUPILOT.nav_settings(CAR, "car", 0.3)}
    assert "WP_PIVOT_ANGLE" not in car and car["PSC_POS_P"].value == CAR_POS_P
    assert math.isclose(car["ATC_TURN_MAX_G"].value, round(1.25 * 1.5 ** 2 / 9.80665, 3))


def test_steering_from_the_servo_functions_asks_for_more_only_when_needed():
    asked = []

    def fetch(names):
        asked.append(tuple(names))
        return _values(SERVO1_FUNCTION=73, SERVO3_FUNCTION=74)

    assert ARDUPILOT.detect_steering({}, fetch) == ("skid", "SERVO1_FUNCTION 73, SERVO3_FUNCTION 74")
    assert asked == [("SERVO1_FUNCTION", "SERVO3_FUNCTION")]
    car = _values(SERVO1_FUNCTION=26, SERVO3_FUNCTION=70)
    assert ARDUPILOT.detect_steering(car, lambda names: car)[0] == "car"
    assert ARDUPILOT.detect_steering({}, lambda names: {}) == ("unknown", "no SERVOn_FUNCTION parameters")


def test_top_speed_from_the_throttle_model_and_the_steering_rate_limit():
    top = ARDUPILOT.max_speed_m_s(_values(CRUISE_SPEED=2.0, CRUISE_THROTTLE=50))
    assert top[0] == 4.0 and "CRUISE_THROTTLE 50" in top[1]
    assert ARDUPILOT.max_speed_m_s(_values(CRUISE_SPEED=2.0)) is None
    assert ARDUPILOT.steering_rate_limit_deg_s(_values(ATC_STR_RAT_MAX=90)) == 90.0
    assert ARDUPILOT.steering_rate_limit_deg_s({}) == 0.0


def test_its_fence_is_rovers_fence_parameters_enabled_last():
    assert ARDUPILOT.fence_action_param == "FENCE_ACTION" and ARDUPILOT.fence_off() == ("FENCE_ENABLE", 0.0)
    assert ARDUPILOT.fence_params("hold") == (("FENCE_TYPE", 4.0), ("FENCE_ACTION", 2.0), ("FENCE_ENABLE", 1.0))
    assert [dict(ARDUPILOT.fence_params(a))["FENCE_ACTION"] for a in ("report", "rtl")] == [0.0, 1.0]
