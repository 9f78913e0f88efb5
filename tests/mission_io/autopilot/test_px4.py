"""mission_io.autopilot.px4: PX4's AUTO sub-modes, start, mission encoding, parameters."""

import math

from mission_io.autopilot.base import Mode
from mission_io.autopilot.px4 import PX4_AUTOPILOT as PX4
from mission_io.paramvalue import ParamValue
from mtusp.vehicle import VehicleModel

SKID = VehicleModel(steering="skid", robot_radius_m=0.3, clearance_m=0.4, speed_m_s=1.0)
CAR = VehicleModel(steering="car", robot_radius_m=0.3, clearance_m=0.4, turn_radius_m=1.0, speed_m_s=1.5)


def _values(**named) -> dict:
    return {n: ParamValue(n, float(v), 6, -1, 0) for n, v in named.items()}


def test_auto_sub_modes_and_the_start():
    assert [PX4.mode_params(m) for m in Mode] == [(1.0, 4.0, 3.0), (1.0, 4.0, 4.0), (1.0, 4.0, 5.0)]
    mission = (4 << 16) | (4 << 24)
    assert PX4.in_mode(mission, Mode.AUTO) and not PX4.in_mode(mission, Mode.HOLD)
    assert not PX4.in_mode(4 << 24, Mode.AUTO)  # the sub-mode alone, in another main mode
    assert [s.name for s in PX4.start_steps(5)] == ["arm", "set AUTO", "start"]  # from its first item


def test_a_waypoint_keeps_its_hold_and_yaw_nan_and_there_is_no_home_item():
    hold, yaw = PX4.waypoint_params(2.6)
    assert hold == 2.6 and math.isnan(yaw)
    assert not (PX4.home_at_seq0 or PX4.writes_in_place or PX4.reverse) and PX4.fence_and_rally
    assert PX4.param_encoding == "bytewise"


def test_nav_settings_for_skid_and_car_plans():
    skid = {s.names[0]: s for s in PX4.nav_settings(SKID, "skid", 0.3)}
    assert skid["RO_SPEED_LIM"].names == ("RO_SPEED_LIM", "GND_SPEED_TRIM") and skid["NAV_ACC_RAD"].value == 0.3
    assert skid["RD_TRANS_DRV_TRN"].value == round(math.radians(30), 4) and "RA_ACC_RAD_MAX" not in skid
    car = {s.names[0]: s for s in PX4.nav_settings(CAR, "car", 0.3)}
    assert car["RA_ACC_RAD_MAX"].optional and "RD_TRANS_DRV_TRN" not in car


def test_steering_from_the_airframe():
    assert PX4.detect_steering({}, lambda names: _values(CA_AIRFRAME=5)) == ("car", "CA_AIRFRAME 5: Rover (Ackermann)")
    assert PX4.detect_steering({}, lambda names: _values(CA_AIRFRAME=13))[0] == "skid"
    assert PX4.detect_steering({}, lambda names: _values(CA_AIRFRAME=1))[0] == "unknown"
    assert PX4.detect_steering({}, lambda names: {}) == ("unknown", "no CA_AIRFRAME parameter")
    assert PX4.max_speed_m_s(_values(RO_MAX_THR_SPEED=3)) == (3.0, "RO_MAX_THR_SPEED 3 m/s")
    assert PX4.max_speed_m_s({}) is None


def test_its_fence_is_armed_by_gf_action_alone():
    from mission_io.autopilot.base import FenceBreach

    assert PX4.fence_action_param == "GF_ACTION" and PX4.fence_off() == ("GF_ACTION", 0.0)
    assert [PX4.fence_params(a) for a in ("report", "hold", "rtl")] == [
        (("GF_ACTION", 1.0),), (("GF_ACTION", 2.0),), (("GF_ACTION", 3.0),)]   # warning, hold mode, return mode
    assert PX4.fence_params(FenceBreach.HOLD) == (("GF_ACTION", 2.0),)
