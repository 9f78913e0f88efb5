"""The vehicle model: the plan's ``vehicle`` block, validated."""

import math

import pytest

from mtusp.errors import PlanInputError
from mtusp.vehicle import VehicleModel


def test_defaults_are_a_skid_rover_at_1_m_s_with_clearance():
    v = VehicleModel()
    assert (v.steering, v.speed_m_s, v.robot_radius_m, v.turn_radius_m) == ("skid", 1.0, 0.0, None)
    assert v.clearance_m == pytest.approx(0.2)


def test_a_car_needs_its_turning_radius():
    with pytest.raises(PlanInputError, match="turn_radius_m"):
        VehicleModel(steering="car")
    with pytest.raises(PlanInputError, match="turn_radius_m"):
        VehicleModel(steering="car", turn_radius_m=0.0)
    assert VehicleModel(steering="car", turn_radius_m=0.9).turn_radius_m == 0.9


@pytest.mark.parametrize("kwargs, name", [
    ({"steering": "tank"}, "steering"), ({"speed_m_s": 0}, "speed_m_s"), ({"speed_m_s": math.inf}, "speed_m_s"),
    ({"clearance_m": -0.1}, "clearance_m"), ({"robot_radius_m": math.nan}, "robot_radius_m"),
    ({"turn_radius_m": -1.0}, "turn_radius_m"),
])
def test_bad_values_are_named(kwargs, name):
    with pytest.raises(PlanInputError, match=name):
        VehicleModel(**kwargs)


def test_json_round_trip_and_unknown_keys():
    v = VehicleModel(steering="car", turn_radius_m=0.9, speed_m_s=2.0, robot_radius_m=0.3, clearance_m=0.1)
    assert VehicleModel.from_json(v.to_json()) == v
    assert VehicleModel.from_json(None) == VehicleModel()
    with pytest.raises(PlanInputError, match="wheelbase"):
        VehicleModel.from_json({"steering": "car", "turn_radius_m": 1.0, "wheelbase": 0.5})
    with pytest.raises(PlanInputError, match="object"):
        VehicleModel.from_json([1, 2])
