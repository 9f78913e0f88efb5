"""The paper's claims and the planner's contracts, on small instances."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mtusp
from mtusp.errors import PlanInputError


def _centre(area, r, c):
    x, y = area.cell_center(r, c)
    return float(x), float(y)


def _assert_valid(result):
    assert result.report.ok, result.report.summary()
    for v in result.plan.vehicles:
        for a, b in zip(v.waypoints, v.waypoints[1:]):
            assert mtusp.segment_free(result.area, a, b)


@pytest.mark.parametrize("method", ["paper", "tabu", "views"])
def test_figure5_cross_maximal_cover_gives_makespan_zero(data_dir, method):
    area = mtusp.read_map(data_dir / "cross.map")
    middle = _centre(area, 5, 5)
    result = mtusp.plan(area, [middle], math.inf, method=method, iterations=20, time_limit_s=None, seed=1)
    _assert_valid(result)
    assert result.plan.makespan_m == 0.0


def test_figure5_cross_disjoint_partition_does_not(data_dir):
    area = mtusp.read_map(data_dir / "cross.map")
    middle = _centre(area, 5, 5)
    result = mtusp.plan(area, [middle], math.inf, method="paper", cover="disjoint", iterations=20,
                        time_limit_s=None, seed=1)
    _assert_valid(result)
    assert len(result.cover) == 3
    assert result.plan.makespan_m > 1.0


def test_alpha_trades_makespan_for_total_and_may_idle_a_vehicle():
    area = mtusp.manhattan(blocks=(3, 3), block_cells=4, street_cells=1)
    corner = _centre(area, area.height - 1, 0)
    plans = {a: mtusp.plan(area, [corner, corner, corner], 2.0, alpha=a, iterations=300, time_limit_s=None, seed=3)
             for a in (0.0, 1.0)}
    for r in plans.values():
        _assert_valid(r)
    assert plans[1.0].plan.makespan_m <= plans[0.0].plan.makespan_m
    assert plans[0.0].plan.total_m <= plans[1.0].plan.total_m
    assert plans[1.0].plan.makespan_m < plans[0.0].plan.makespan_m  # a real trade on this instance
    idle = [v.id for v in plans[0.0].plan.vehicles if v.length_m == 0.0]
    assert idle, "with alpha = 0 and one shared start some vehicle stays home"


def test_same_seed_and_iterations_give_the_same_plan():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [_centre(area, 31, 0), _centre(area, 0, 31)]
    runs = [mtusp.plan(area, starts, 6.0, iterations=40, time_limit_s=None, seed=11).plan.to_json() for _ in range(2)]
    for r in runs:
        r["stats"].pop("seconds")
        r["stats"].pop("seconds_setup")
    assert runs[0] == runs[1]
    assert runs[0]["stats"]["seed"] == 11


def test_plan_json_contract_round_trips():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    result = mtusp.plan(area, [_centre(area, 31, 0)], 8.0, iterations=10, time_limit_s=None, seed=1)
    data = json.loads(json.dumps(result.plan.to_json()))
    assert set(data) >= {"vehicles", "sensor_range", "alpha", "objective", "stats"}
    assert set(data["stats"]) >= {"sets", "seconds", "iterations", "seed"}
    v = data["vehicles"][0]
    assert v["id"] == "ugv1" and v["waypoints"][0] == list(_centre(area, 31, 0))
    assert all(0 <= i < len(v["waypoints"]) for i in v["surveillance"])
    back = mtusp.Plan.from_json(data)
    assert back.makespan_m == pytest.approx(data["objective"]["makespan"], abs=1e-5)
    assert back.vehicles[0].surveillance == tuple(v["surveillance"])


def test_unreachable_cells_are_reported_and_left_out():
    free = np.ones((8, 12), dtype=bool)
    free[:, 6] = False  # two rooms, no door
    area = mtusp.from_array(free)
    result = mtusp.plan(area, [_centre(area, 4, 1)], 3.0, iterations=10, time_limit_s=None)
    _assert_valid(result)
    assert result.report.unreachable_cells == 8 * 5 and result.report.target_cells == 8 * 6


def test_replanning_only_what_is_unseen_with_a_warm_start():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [_centre(area, 31, 0), _centre(area, 0, 31)]
    first = mtusp.plan(area, starts, 6.0, iterations=30, time_limit_s=None, seed=2)
    seen = mtusp.seen_mask(area, first.plan.vehicles[0].waypoints, 6.0)
    unseen = area.free & ~seen
    survivor = first.plan.vehicles[1]
    again = mtusp.plan(area, [tuple(survivor.waypoints[0])], 6.0, unseen=unseen, warm_start=first.plan,
                       vehicle_ids=["ugv2"], iterations=30, time_limit_s=None, seed=2)
    _assert_valid(again)
    assert again.report.target_cells == int((unseen & again.targets).sum()) < int(area.free.sum())
    assert (mtusp.seen_mask(area, again.plan.vehicles[0].waypoints, 6.0) | seen)[area.free].all()


def test_a_vehicle_with_a_head_start_gets_a_shorter_route_and_the_plan_still_sees_everything():
    """A head start (what a rover at low battery has already spent of its range, fleet.battery) counts on
    top of its route: the search balances route plus head start, so that vehicle drives less."""
    from mtusp.params import PlanParams

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [_centre(area, 31, 0), _centre(area, 31, 31), _centre(area, 0, 31)]
    lengths = {}
    for head in (0.0, 30.0):
        params = PlanParams(sensor_range_m=8.0, iterations=200, time_limit_s=None, seed=1,
                            head_starts_m=(0.0, 0.0, head))
        result = mtusp.plan_with(area, starts, params)
        _assert_valid(result)
        lengths[head] = [v.length_m for v in result.plan.vehicles]
    assert lengths[30.0][2] < lengths[0.0][2] - 10.0, lengths
    assert lengths[30.0][2] + 30.0 <= max(lengths[30.0][:2]) + 5.0, lengths     # balanced with its head start


@pytest.mark.parametrize("kwargs, message", [
    (dict(starts=[]), "no vehicle"),
    (dict(sensor_range_m=0.0), "must be positive"),
    (dict(sensor_range_m=-3.0), "must be positive"),
    (dict(alpha=1.5), r"alpha = 1.5 must be in \[0, 1\]"),
    (dict(starts=[(100.0, 1.0)]), "start 1: point .* is outside the map"),
    (dict(starts=[(0.5, 31.5), (0.5, 0.5)], method="magic"), "unknown method"),
    (dict(iterations=None), "never stops"),
])
def test_bad_requests_name_the_problem(kwargs, message):
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    args = dict(starts=[_centre(area, 31, 0)], sensor_range_m=5.0)
    args.update(kwargs)
    starts = args.pop("starts")
    rng = args.pop("sensor_range_m")
    args.setdefault("iterations", 1)
    with pytest.raises(PlanInputError, match=message):
        mtusp.plan(area, starts, rng, time_limit_s=None, **args)


def test_start_in_an_obstacle_is_refused():
    free = np.ones((4, 4), dtype=bool)
    free[1, 1] = False
    area = mtusp.from_array(free)
    with pytest.raises(PlanInputError, match="start 1 .* lies in an obstacle"):
        mtusp.plan(area, [_centre(area, 1, 1)], 2.0, time_limit_s=None, iterations=1)


small_maps = st.tuples(st.integers(4, 12), st.integers(4, 12), st.floats(0.0, 0.45), st.integers(0, 10_000))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_maps, st.sampled_from([1.5, 3.0, math.inf]), st.integers(1, 3), st.sampled_from(["views", "tabu", "paper"]),
       st.sampled_from(["free", "start"]))
def test_every_plan_on_random_maps_verifies(shape_rho_seed, sensor_range, vehicles, method, finish):
    h, w, rho, seed = shape_rho_seed
    area = mtusp.random_area((h, w), rho, seed=seed)
    free = np.argwhere(area.free)
    if len(free) == 0:
        return
    rng = np.random.default_rng(seed)
    starts = [_centre(area, *free[rng.integers(len(free))]) for _ in range(vehicles)]
    result = mtusp.plan(area, starts, sensor_range, iterations=15, time_limit_s=None, seed=seed, method=method,
                        finish=finish)
    _assert_valid(result)
    for v, s in zip(result.plan.vehicles, starts):
        assert tuple(v.waypoints[0]) == s
        if finish == "start":
            assert tuple(v.waypoints[-1]) == s
