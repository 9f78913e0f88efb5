"""mtusp.setsplan: the sets methods' stages (tabu, paper): the set-up on a cover, the searches' counts,
a warm start's routes."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from mtusp.errors import PlanInputError
from mtusp.setsplan import _warm_routes, prepare


def _area():
    return mtusp.read_map(mtusp.bundled_map("random-32-32-10"))


def test_prepare_checks_its_inputs_when_called_alone():
    area = _area()
    with pytest.raises(PlanInputError, match="unknown cover 'round'"):
        prepare(area, [(1.0, 1.0)], 6.0, cover="round")
    with pytest.raises(PlanInputError, match="start 1: point"):
        prepare(area, [(100.0, 1.0)], 6.0)
    with pytest.raises(PlanInputError, match=r"unseen mask has shape \(2, 2\), the map \(32, 32\)"):
        prepare(area, [(1.0, 1.0)], 6.0, unseen=np.ones((2, 2), dtype=bool))
    inst = prepare(area, [(1.0, 1.0), (30.0, 30.0)], 6.0, finish="start")
    assert inst.finish_nodes == inst.start_nodes and len(inst.start_nodes) == 2
    covered = np.zeros(area.shape, dtype=bool)
    for q in inst.cover.rects:
        covered[q.r0:q.r1 + 1, q.c0:q.c1 + 1] = True
    assert covered[inst.targets].all() and inst.cover.kind == "maximal"


def test_the_search_counts_are_the_sum_of_the_set_and_the_point_search():
    area = _area()
    starts = [(1.0, 1.0), (30.0, 30.0)]
    sets_only = mtusp.plan(area, starts, 6.0, method="paper", iterations=7, time_limit_s=None, seed=2)
    assert sets_only.plan.stats.iterations == 7 and sets_only.plan.stats.sets == len(sets_only.cover)
    both = mtusp.plan(area, starts, 6.0, method="tabu", iterations=8, time_limit_s=None, seed=2, set_search_share=0.5)
    points_only = mtusp.plan(area, starts, 6.0, method="tabu", iterations=8, time_limit_s=None, seed=2)
    assert points_only.plan.stats.iterations == 8  # share 0: no set search, the point search's 8
    assert both.plan.stats.iterations == 4 + 8     # half the bound for the sets, then the points'
    assert both.report.ok and points_only.report.ok


def test_a_warm_start_keeps_each_survivors_sets_in_the_order_it_passed_them():
    area = _area()
    starts = [(1.0, 1.0), (30.0, 30.0)]
    first = mtusp.plan(area, starts, 6.0, method="tabu", iterations=10, time_limit_s=None, seed=2)
    rects = first.cover.rects
    routes = _warm_routes(first.plan, ["ugv2", "gone"], rects, area)
    assert routes[1] == [] and len(routes[0]) > 0 and len(set(routes[0])) == len(routes[0])
    wps = first.plan.vehicles[1].waypoints
    u, v = area.to_grid(wps[:, 0], wps[:, 1])
    rr, cc = np.floor(v).astype(int), np.floor(u).astype(int)
    first_hit = [int(np.flatnonzero(rects[j].contains(rr, cc))[0]) for j in routes[0]]
    assert first_hit == sorted(first_hit)
