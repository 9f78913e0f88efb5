"""Dropping viewpoints: what is kept (with the starts) still sees every target cell."""

import numpy as np
from hypothesis import given, settings, strategies as st

import mtusp
from mtusp.construct import construct, nearest_sets, order_by_distance
from mtusp.planner import prepare
from mtusp.prune import ViewCache, prune_stops


def _constructed(area, starts, r):
    inst = prepare(area, starts, r)
    o, cand, rg = inst.oracle, inst.cand, inst.route_graph
    near = nearest_sets(o.set_distances(cand.set_nodes), 10)
    start_dist = np.array([o.D[np.ix_(s, inst.start_nodes)].min() for s in cand.set_nodes])
    states = construct(rg, len(starts), alpha=1.0, near=near, order=order_by_distance(start_dist))
    return inst, [rg.choose(vi, s.seq) for vi, s in enumerate(states)]


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 1000), r=st.sampled_from([2.0, 3.5, 6.0]))
def test_kept_viewpoints_still_see_everything(seed, r):
    area = mtusp.random_area((14, 14), 0.2, seed=seed)
    rr, cc = np.nonzero(area.free)
    starts = [tuple(map(float, area.cell_center(rr[0], cc[0])))]
    inst, routes = _constructed(area, starts, r)
    views = ViewCache(inst.area, inst.cand.cells, inst.targets, r)
    fixed = [views.point_view(s) for s in starts]
    kept = prune_stops(routes, inst.start_nodes, fixed, views, inst.oracle, inst.finish_nodes)
    # order kept, nothing added
    for before, after in zip(routes, kept):
        it = iter(before)
        assert all(any(p == q for q in it) for p in after)
    xs, ys = area.cell_center(inst.cand.cells[:, 0], inst.cand.cells[:, 1])
    points = [starts[0]] + [(float(xs[p]), float(ys[p])) for route in kept for p in route]
    seen = mtusp.seen_mask(area, points, r, inst.targets)
    assert seen[inst.targets].all()


def test_a_point_seen_from_the_start_is_dropped():
    """An open 5 x 5 room, infinite range: the start sees everything, so no stop is needed."""
    area = mtusp.from_array(np.ones((5, 5), dtype=bool))
    starts = [(0.5, 0.5)]
    inst, routes = _constructed(area, starts, float("inf"))
    views = ViewCache(inst.area, inst.cand.cells, inst.targets, float("inf"))
    kept = prune_stops(routes, inst.start_nodes, [views.point_view(starts[0])], views, inst.oracle, None)
    assert kept == [[]]
