"""fleet.coordinator_config: the loop's tuning, checked where it enters; every plan's parameters from it."""

from __future__ import annotations

import math

import pytest

from fleet.coordinator_config import CoordinatorConfig
from mtusp.errors import PlanInputError
from mtusp.params import RUN_SEED, PlanParams
from mtusp.variants import Finish
from mtusp.vehicle import VehicleModel


def test_the_planning_defaults_are_the_planners_own():
    config = CoordinatorConfig(sensor_range_m=5.0)
    defaults = PlanParams(sensor_range_m=5.0)
    for name in ("alpha", "finish", "vehicle", "separation_m"):
        assert getattr(config, name if name != "vehicle" else "vehicle_model") == getattr(defaults, name), name
    assert config.seed == RUN_SEED


def test_every_plan_of_the_run_gets_the_configs_knobs():
    model = VehicleModel(speed_m_s=0.7, robot_radius_m=0.25)
    config = CoordinatorConfig(sensor_range_m=6.0, alpha=0.5, finish="start", seed=9, plan_iterations=40,
                               vehicle_model=model, separation_m=0.4, replan_seconds=0.8)
    first, replan = config.plan_params(config.plan_seconds), config.plan_params(config.replan_seconds)
    assert (first.time_limit_s, replan.time_limit_s) == (3.0, 0.8)
    for p in (first, replan):
        assert (p.sensor_range_m, p.alpha, p.finish, p.seed, p.iterations, p.vehicle, p.separation_m) == \
            (6.0, 0.5, Finish.START, 9, 40, model, 0.4)


@pytest.mark.parametrize("field, value", [("plan_seconds", 0.0), ("replan_seconds", -1.0),
                                          ("update_period_s", math.nan), ("time_scale", 0.0)])
def test_a_time_that_is_not_positive_is_refused_naming_it(field, value):
    with pytest.raises(ValueError, match=f"^{field}="):
        CoordinatorConfig(sensor_range_m=5.0, **{field: value})


def test_bounds_that_would_never_end_or_never_start_are_refused():
    with pytest.raises(ValueError, match="run_timeout_s=0"):
        CoordinatorConfig(sensor_range_m=5.0, run_timeout_s=0.0)
    with pytest.raises(ValueError, match="plan_iterations=0"):
        CoordinatorConfig(sensor_range_m=5.0, plan_iterations=0)
    assert CoordinatorConfig(sensor_range_m=5.0, run_timeout_s=None).run_timeout_s is None   # from the plans


def test_a_bad_planning_knob_is_refused_when_the_config_is_made():
    with pytest.raises(PlanInputError, match="alpha"):
        CoordinatorConfig(sensor_range_m=5.0, alpha=1.5)
    with pytest.raises(PlanInputError, match="finish"):
        CoordinatorConfig(sensor_range_m=5.0, finish="home")
