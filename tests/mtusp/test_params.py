"""mtusp.params: the planning knobs checked where they enter; the rules that need the map, on every path."""

import math

import numpy as np
import pytest

import mtusp
from mtusp.errors import PlanInputError
from mtusp.params import DEFAULT_TIME_LIMIT_S, PlanParams, start_cells
from mtusp.variants import CoverKind, Finish, Method
from mtusp.vehicle import VehicleModel, rover_model


def test_defaults_are_the_libraries_and_strings_become_members():
    p = PlanParams(sensor_range_m=5.0, method="tabu", cover="disjoint", finish="start")
    assert p.method is Method.TABU and p.cover is CoverKind.DISJOINT and p.finish is Finish.START
    assert p.time_limit_s == DEFAULT_TIME_LIMIT_S and p.seed == 0 and p.vehicle == VehicleModel()
    assert p.share == 0.0 and PlanParams(sensor_range_m=5.0, method="paper").share == 1.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(method="magic"), r"unknown method 'magic'; choose from views, tabu, paper"),
    (dict(cover="round"), r"unknown cover 'round'; choose from maximal, disjoint"),
    (dict(finish="home"), r"finish 'home' must be 'free' or 'start'"),
    (dict(sensor_range_m=0.0), "must be positive"),
    (dict(alpha=-0.1), r"alpha = -0.1 must be in \[0, 1\]"),
    (dict(time_limit_s=math.inf), "must be finite"),
    (dict(time_limit_s=None), "never stops"),
    (dict(iterations=-1), "must not be negative"),
    (dict(separation_m=-0.1), "separation"),
    (dict(set_search_share=2.0), "set_search_share"),
    (dict(vehicle="car"), "vehicle must be a VehicleModel"),
    (dict(head_starts_m=(0.0, -1.0)), r"head starts \[0.0, -1.0\] m must be finite numbers >= 0"),
    (dict(head_starts_m=(math.inf,)), "head starts"),
    (dict(head_starts_m=(1.0,), method="tabu"), r"head starts are the method views' \(not tabu\)"),
    (dict(sensor_range_m=0.25, vehicle=rover_model()), "view_margin_m = 0.25 must be less than the sensor range"),
])
def test_a_bad_knob_is_refused_when_the_params_are_built(kwargs, message):
    args = dict(sensor_range_m=5.0)
    args.update(kwargs)
    with pytest.raises(PlanInputError, match=message):
        PlanParams(**args)


def test_a_range_past_the_diagonal_is_unlimited_on_every_path():
    area = mtusp.from_array(np.ones((4, 6), dtype=bool))  # 4 x 6 m: diagonal 7.2 m
    said = []
    assert PlanParams(sensor_range_m=7.0).fitted(area, said.append).sensor_range_m == 7.0 and not said
    wide = PlanParams(sensor_range_m=8.0).fitted(area, said.append)
    assert wide.sensor_range_m == math.inf and "reaches across the whole map (7.2 m)" in said[0]
    # the library takes the rule too (it was the command line's alone): the plan is for walls alone
    res = mtusp.plan(area, [(0.5, 0.5)], 8.0, time_limit_s=None, iterations=2)
    assert res.plan.sensor_range_m == math.inf


def test_a_car_whose_turning_circle_does_not_fit_the_map_is_refused():
    area = mtusp.from_array(np.ones((4, 12), dtype=bool))
    car = VehicleModel(steering="car", turn_radius_m=2.5)
    with pytest.raises(PlanInputError, match="a car that turns on a 5 m circle cannot turn round in this 12 x 4 m map"):
        PlanParams(sensor_range_m=3.0, vehicle=car).fitted(area)
    with pytest.raises(PlanInputError, match="cannot turn round"):
        mtusp.plan(area, [(0.5, 0.5)], 3.0, time_limit_s=None, iterations=1, vehicle=car)
    PlanParams(sensor_range_m=3.0, vehicle=VehicleModel(steering="car", turn_radius_m=2.0)).fitted(area)


def test_start_cells_name_the_bad_start():
    free = np.ones((4, 4), dtype=bool)
    free[1, 1] = False
    area = mtusp.from_array(free)
    assert start_cells(area, [(0.5, 0.5), (2.5, 3.5)]) == [(3, 0), (0, 2)]
    with pytest.raises(PlanInputError, match="no vehicle"):
        start_cells(area, [])
    with pytest.raises(PlanInputError, match=r"start 2 \(1.5, 2.5\) lies in an obstacle"):
        start_cells(area, [(0.5, 0.5), (1.5, 2.5)])
    with pytest.raises(PlanInputError, match="start 1 .* touches an obstacle"):
        start_cells(area, [(2.0, 2.5)])


@pytest.mark.parametrize("method", list(Method))
def test_an_unseen_mask_not_of_the_maps_shape_is_refused_by_every_method(method):
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    with pytest.raises(PlanInputError, match=r"^unseen mask has shape \(31, 32\), the map \(32, 32\)$"):
        mtusp.plan(area, [(1.0, 1.0)], 6.0, method=method, iterations=1, unseen=np.ones((31, 32), dtype=bool))
