"""Sane bounds on what a plan asks of a rover (mtusp/limits.py)."""

import pytest

from mtusp.errors import PlanInputError
from mtusp.limits import MAX_SPEED_M_S, check_vehicle_limits, lateral_g
from mtusp.vehicle import VehicleModel


def test_speed_is_bounded_unless_a_higher_bound_is_given():
    check_vehicle_limits(VehicleModel(speed_m_s=MAX_SPEED_M_S))
    with pytest.raises(PlanInputError, match="1e\\+06 m/s is above the 10 m/s"):
        check_vehicle_limits(VehicleModel(speed_m_s=1e6))
    check_vehicle_limits(VehicleModel(speed_m_s=12.0), 15.0)
    with pytest.raises(PlanInputError, match="above the 2 m/s"):
        check_vehicle_limits(VehicleModel(speed_m_s=3.0), 2.0)


def test_a_car_plan_needing_more_than_one_g_sideways_is_refused():
    assert lateral_g(3.0, 1.0) == pytest.approx(0.9177, abs=1e-4)
    check_vehicle_limits(VehicleModel(steering="car", turn_radius_m=1.0, speed_m_s=3.0))
    with pytest.raises(PlanInputError, match="needs 2.55 g of lateral acceleration.*at most 3.13 m/s"):
        check_vehicle_limits(VehicleModel(steering="car", turn_radius_m=1.0, speed_m_s=5.0))
    with pytest.raises(PlanInputError, match="a unit error"):
        check_vehicle_limits(VehicleModel(steering="car", turn_radius_m=1e6, speed_m_s=1.0))
