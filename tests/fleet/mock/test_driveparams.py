"""The driving model's numbers: Rover's defaults, and what the parameter table makes of them."""

from __future__ import annotations

import pytest

from fleet.mock import driveparams as dp
from fleet.mock.params import ParamTable


def test_the_lateral_acceleration_is_turn_max_g_in_m_s2():
    p = dp.DriveParams(skid=True, speed_m_s=2.0, radius_m=1.0, turn_max_g=0.5)
    assert p.lat_accel_m_s2 == pytest.approx(0.5 * 9.80665)


def test_the_parameter_table_drives_with_rovers_defaults_and_the_fitted_lags():
    skid = ParamTable.defaults(speed_m_s=2.0, radius_m=1.0).drive()
    assert skid.skid and (skid.pos_p, skid.vel_p) == (dp.POS_P, dp.VEL_P)
    assert (skid.speed_lag_s, skid.turn_lag_s) == (dp.SPEED_LAG_S, dp.TURN_LAG_S)
    car_table = ParamTable.defaults(speed_m_s=2.0, radius_m=1.0)
    car_table.set("SERVO1_FUNCTION", 26)
    car_table.set("SERVO3_FUNCTION", 70)
    car = car_table.drive()
    assert not car.skid and (car.speed_lag_s, car.turn_lag_s) == (dp.CAR_SPEED_LAG_S, dp.CAR_TURN_LAG_S)
