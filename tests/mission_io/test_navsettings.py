"""What a plan's vehicle block needs from the autopilot, and applying it on a mock rover.

Pure rules first (no traffic), then the mock rover over loopback: steering from the
servo functions, refusal of a skid plan on a car-like rover, set and read back, keep_params.
Against ArduPilot SITL (skid and car): tests/sitl/test_params_sitl.py.
``mtusp upload`` applying them: tests/app/test_navsettings.py.
"""

from __future__ import annotations

import logging
import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.navsettings import (SteeringMismatchError, apply_nav_settings, model_from_plan,  # noqa: E402
                                    required_settings, shortest_leg_m, waypoint_radius_m)
from mission_io.params import VehicleParams  # noqa: E402
from mtusp.vehicle import VehicleModel  # noqa: E402

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.2, retries=2)
SKID = VehicleModel(steering="skid", robot_radius_m=0.3, clearance_m=0.4, speed_m_s=1.0)
CAR = VehicleModel(steering="car", robot_radius_m=0.3, clearance_m=0.4, turn_radius_m=1.0, speed_m_s=1.5)


def _by_name(settings):
    return {s.names[0]: s for s in settings}


# -- pure rules --------------------------------------------------------------------------------

def test_waypoint_radius_follows_clearance_and_leg_within_bounds():
    assert waypoint_radius_m(SKID) == 0.4
    assert waypoint_radius_m(VehicleModel(clearance_m=2.0)) == 0.5           # capped
    assert waypoint_radius_m(VehicleModel(clearance_m=0.1)) == 0.25          # floor
    assert waypoint_radius_m(VehicleModel(clearance_m=0.0)) == 0.25          # no margin: the floor
    assert waypoint_radius_m(VehicleModel(clearance_m=2.0), min_leg_m=0.7) == 0.35  # half the shortest leg
    assert waypoint_radius_m(VehicleModel(clearance_m=2.0), min_leg_m=0.1) == 0.25


def test_shortest_leg_skips_repeated_points():
    assert shortest_leg_m([(0, 0), (0, 0), (3, 4), (3, 5)]) == 1.0
    assert shortest_leg_m([(1, 1)]) is None


def test_ardupilot_skid_plan_settings():
    s = _by_name(required_settings(SKID, "ardupilot", "skid"))
    assert s["WP_SPEED"].names == ("WP_SPEED", "CRUISE_SPEED") and s["WP_SPEED"].value == 1.0
    assert s["WP_RADIUS"].value == 0.4
    assert s["WP_PIVOT_ANGLE"].value == 30
    assert s["WP_PIVOT_RATE"].rule == "at_least" and s["WP_PIVOT_RATE"].wanted == 60
    assert "ATC_TURN_MAX_G" not in s
    assert "CRUISE_SPEED" not in s  # the throttle calibration is left alone


def test_ardupilot_car_plan_settings_turn_g_only_as_a_lower_bound():
    s = _by_name(required_settings(CAR, "ardupilot", "car"))
    assert "WP_PIVOT_ANGLE" not in s
    g = s["ATC_TURN_MAX_G"]
    assert g.rule == "at_least" and g.value == pytest.approx(1.25 * 1.5 ** 2 / (9.80665 * 1.0), abs=1e-3)
    assert g.satisfied(0.6, 9) and not g.satisfied(0.2, 9)
    fast = VehicleModel(steering="car", turn_radius_m=0.5, speed_m_s=20.0)
    assert _by_name(required_settings(fast, "ardupilot", "car"))["ATC_TURN_MAX_G"].value == 10.0
    # the position controller: both loops raised, the velocity loop at four times the position gain
    pos, vel = s["PSC_POS_P"], s["PSC_VEL_P"]
    assert (pos.rule, pos.value, vel.rule, vel.value) == ("at_least", 1.0, "at_least", 4.0)
    assert vel.satisfied(5.0, 9) and not vel.satisfied(1.0, 9) and not pos.satisfied(0.5, 9)
    assert "PSC_POS_P" not in _by_name(required_settings(SKID, "ardupilot", "skid"))


def test_px4_settings():
    s = _by_name(required_settings(SKID, "px4", "skid"))
    assert s["RO_SPEED_LIM"].names == ("RO_SPEED_LIM", "GND_SPEED_TRIM")
    assert s["NAV_ACC_RAD"].value == 0.4
    assert s["RD_TRANS_DRV_TRN"].value == pytest.approx(math.radians(30), abs=1e-4)
    car = _by_name(required_settings(CAR, "px4", "car"))
    assert car["RA_ACC_RAD_MAX"].value == 0.4 and "RD_TRANS_DRV_TRN" not in car


def test_model_from_plan_defaults_to_the_skid_rover():
    assert model_from_plan({"vehicles": []}) == VehicleModel()
    assert model_from_plan({"vehicle": CAR.to_json()}) == CAR


# -- on the mock rover ----------------------------------------------------------------------------

@pytest.fixture
def fleet():
    """Fresh rovers for each test (the tests change their parameters; none relies on another's)."""
    specs = [RoverSpec(sysid=s, **HOME) for s in (1, 2)] + [RoverSpec(sysid=3, flavour="px4", **HOME)]
    with MockFleet.spawn(specs) as f:
        links = [MavLink(r.url) for r in f.rovers]
        try:
            for link, r in zip(links, f.rovers):
                link.wait_heartbeat(r.sysid, timeout=5.0)
            yield f, links
        finally:
            for link in links:
                link.close()


def _make_car(params: VehicleParams) -> None:
    params.set("SERVO1_FUNCTION", 26)  # ground steering
    params.set("SERVO3_FUNCTION", 70)  # throttle


def test_skid_rover_gets_the_skid_plan_settings_and_a_second_apply_changes_nothing(fleet):
    _, links = fleet
    p = VehicleParams(links[0], 1, vehicle="ugv1", **FAST)
    before = p.read_many(["WP_SPEED", "WP_RADIUS", "WP_PIVOT_ANGLE", "CRUISE_SPEED"])
    report = apply_nav_settings(p, SKID, vehicle="ugv1")
    assert report.steering == "skid" and report.steering_evidence == "SERVO1_FUNCTION 73, SERVO3_FUNCTION 74"
    changed = {c.name: (c.old, c.new) for c in report.changed}
    assert changed["WP_SPEED"] == (before["WP_SPEED"].value, 1.0)
    assert changed["WP_RADIUS"][1] == pytest.approx(0.4)
    assert changed["WP_PIVOT_ANGLE"] == (before["WP_PIVOT_ANGLE"].value, 30.0)
    assert "CRUISE_SPEED" not in changed and not report.kept and not report.missing
    fresh = VehicleParams(links[0], 1, **FAST)  # read back by another facade: no cache involved
    assert fresh.get("WP_SPEED") == 1.0 and fresh.get("WP_PIVOT_ANGLE") == 30.0
    assert fresh.get("CRUISE_SPEED") == before["CRUISE_SPEED"].value
    again = apply_nav_settings(VehicleParams(links[0], 1, **FAST), SKID, vehicle="ugv1")
    assert again.changed == () and "already as the plan needs" in again.summary()


def test_skid_plan_on_a_car_rover_is_refused_in_one_line_and_nothing_changes(fleet):
    _, links = fleet
    p = VehicleParams(links[1], 2, vehicle="ugv2", **FAST)
    _make_car(p)
    speed = p.get("WP_SPEED")
    with pytest.raises(SteeringMismatchError) as err:
        apply_nav_settings(p, SKID, vehicle="ugv2")
    assert str(err.value) == ("vehicle ugv2 is a car-like rover (SERVO1_FUNCTION 26, SERVO3_FUNCTION 70) but the "
                              "plan needs skid steering (turns in place); plan with --steering car --turn-radius R")
    assert "\n" not in str(err.value)
    assert VehicleParams(links[1], 2, **FAST).get("WP_SPEED") == speed


def test_car_plan_on_a_car_rover_and_on_a_skid_rover(fleet):
    _, links = fleet
    _make_car(VehicleParams(links[1], 2, **FAST))
    car = apply_nav_settings(VehicleParams(links[1], 2, **FAST), CAR, vehicle="ugv2")
    assert car.steering == "car"
    names = {c.name for c in car.changed}
    assert {"WP_SPEED", "WP_RADIUS"} <= names and "WP_PIVOT_ANGLE" not in names
    assert "ATC_TURN_MAX_G" not in names  # 0.6 g already allows 1.5 m/s on a 1 m radius
    gains = {c.name: (c.old, c.new) for c in car.changed if c.name.startswith("PSC_")}
    assert gains == {"PSC_POS_P": (pytest.approx(0.2), 1.0), "PSC_VEL_P": (1.0, 4.0)}, gains
    tight = VehicleModel(steering="car", turn_radius_m=1.0, speed_m_s=3.0, clearance_m=0.4)
    g = {c.name: c for c in apply_nav_settings(VehicleParams(links[1], 2, **FAST), tight).changed}
    assert g["ATC_TURN_MAX_G"].new == pytest.approx(1.25 * 9 / 9.80665, abs=1e-3)
    on_skid = apply_nav_settings(VehicleParams(links[0], 1, **FAST), CAR, vehicle="ugv1")
    assert on_skid.steering == "skid"  # a car plan on a skid rover is fine


def test_keep_params_changes_nothing_and_warns(fleet, caplog):
    _, links = fleet
    p = VehicleParams(links[0], 1, vehicle="ugv1", **FAST)
    slow = VehicleModel(steering="skid", clearance_m=0.4, speed_m_s=0.8)
    apply_nav_settings(p, slow, vehicle="ugv1")          # all as the plan needs, then one changed
    p.set("WP_SPEED", 2.5)
    with caplog.at_level(logging.WARNING, logger="mission_io.navsettings"):
        report = apply_nav_settings(p, slow, vehicle="ugv1", keep_params=True)
    assert report.changed == ()
    assert [(c.name, c.old, c.new) for c in report.kept] == [("WP_SPEED", 2.5, 0.8)]
    assert "WP_SPEED is 2.5, the plan needs 0.8" in caplog.text
    assert VehicleParams(links[0], 1, **FAST).get("WP_SPEED") == 2.5
    assert "kept (--keep-params) WP_SPEED 2.5 (plan needs 0.8)" in report.summary()


def test_px4_mock_old_speed_name_and_unknown_steering(fleet, caplog):
    _, links = fleet
    p = VehicleParams(links[2], 3, vehicle="ugv3", **FAST)
    with caplog.at_level(logging.WARNING, logger="mission_io.navsettings"):
        report = apply_nav_settings(p, SKID, vehicle="ugv3")
    assert report.flavour == "px4" and report.steering == "unknown"
    assert "steering type unknown (no CA_AIRFRAME parameter)" in caplog.text
    changed = {c.name: c.new for c in report.changed}
    assert changed["GND_SPEED_TRIM"] == 1.0 and changed["NAV_ACC_RAD"] == pytest.approx(0.4)
    assert report.missing == ()  # RD_TRANS_DRV_TRN is optional, RO_SPEED_LIM has its fallback


def test_the_pivot_rate_set_is_capped_at_the_vehicles_steering_rate_limit():
    with MockFleet.spawn([RoverSpec(sysid=1, upload_item_interval_ms=1.0, **HOME)]) as f:
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            params = VehicleParams(link, 1, **FAST)
            params.set("ATC_STR_RAT_MAX", 40.0)
            params.set("WP_PIVOT_RATE", 10)
            report = apply_nav_settings(params, SKID)
            assert {c.name: c.new for c in report.changed}["WP_PIVOT_RATE"] == 40  # not 60: the rover's limit
            assert dict(report.limits)["ATC_STR_RAT_MAX"] == 40.0
