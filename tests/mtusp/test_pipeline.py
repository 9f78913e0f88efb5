"""mtusp.pipeline: the stages after a method's search written once (shaping, timing, check, stats),
the same for every method; the cells to see."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from mtusp.params import PlanParams
from mtusp.pipeline import targets_of
from mtusp.planner import plan_with, request, run_request
from mtusp.zones import KeepOut, Zone, ZoneKind


def _area():
    free = np.ones((8, 10), dtype=bool)
    free[2:6, 4] = False
    free[0:3, 8:] = False
    free[0, 9] = True  # walled in: no vehicle reaches it
    free[1, 8:] = False
    free[0, 8] = False
    return mtusp.from_array(free)


def test_targets_are_the_reached_free_cells_still_unseen_and_the_rest_is_said():
    area = _area()
    reached = area.free.copy()
    reached[0, 9] = False
    said = []
    targets, unreachable = targets_of(area, reached, None, said.append)
    assert unreachable == 1 and (targets == reached).all() and "1 free cells are unreachable" in said[0]
    unseen = np.zeros(area.shape, dtype=bool)
    unseen[:, :3] = True
    targets, unreachable = targets_of(area, reached, unseen, said.append)
    assert unreachable == 0 and (targets == (area.free & unseen)).all() and len(said) == 1


@pytest.mark.parametrize("method", ["views", "tabu", "paper"])
def test_every_method_leaves_the_same_shaped_timed_and_checked_plan(method):
    area = _area()
    zones = KeepOut((Zone(ZoneKind.EXCLUSION, centre_m=(1.0, 1.0), radius_m=0.4),))
    params = PlanParams(sensor_range_m=3.0, method=method, time_limit_s=None, iterations=5, seed=1,
                        separation_m=0.3, keep_out=zones)
    res = plan_with(area, [(0.5, 7.5), (9.5, 4.5)], params)
    assert res.report.ok, res.report.summary()
    p = res.plan
    assert p.stats.method == method and p.stats.target_cells == int(res.targets.sum()) == int(area.free.sum()) - 1
    assert p.stats.unreachable_cells == 1 and "deconfliction" in p.stats.extra
    assert all(v.times_s is not None for v in p.vehicles) and p.separation_m == 0.3
    assert p.keep_out == zones and p.verification is not None
    assert (res.cover is None) == (method == "views") and (res.reuse is not None) == (method == "views")
    assert res.objective == pytest.approx(p.makespan_m)


def test_a_request_is_checked_before_it_is_planned():
    area = _area()
    params = PlanParams(sensor_range_m=3.0, time_limit_s=None, iterations=3)
    with pytest.raises(mtusp.PlanInputError, match="start 1 .* lies in an obstacle"):
        request(area, [(4.5, 3.5)], params)
    with pytest.raises(mtusp.PlanInputError, match="need 2 distinct vehicle ids"):
        request(area, [(0.5, 7.5), (9.5, 4.5)], params, vehicle_ids=["a", "a"])
    req = request(area, [(0.5, 7.5)], params, vehicle_ids=["a"])
    assert req.start_cells == [(0, 0)] and req.ids == ["a"]
    assert [v.id for v in run_request(req).plan.vehicles] == ["a"]
