"""The first plan: greedy insertion, nearest sets, the order of insertion."""

import numpy as np
import pytest

import mtusp
from mtusp.construct import construct, nearest_sets, order_by_distance
from mtusp.objective import objective
from mtusp.planner import prepare


def test_nearest_sets_by_hand():
    d = np.array([[0.0, 1.0, 5.0, 2.0],
                  [1.0, 0.0, 3.0, 9.0],
                  [5.0, 3.0, 0.0, 4.0],
                  [2.0, 9.0, 4.0, 0.0]])
    assert nearest_sets(d, 2).tolist() == [[1, 3], [0, 2], [1, 3], [0, 2]]
    assert nearest_sets(d, 10).shape == (4, 3)  # never more than the other sets
    assert nearest_sets(d[:1, :1], 3).shape == (1, 0)


def test_order_by_distance_is_stable():
    assert order_by_distance(np.array([3.0, 1.0, 3.0, 0.0])) == [3, 1, 0, 2]


@pytest.fixture(scope="module")
def instance():
    area = mtusp.random_area((12, 12), 0.2, seed=5)
    rr, cc = np.nonzero(area.free)
    starts = [tuple(map(float, area.cell_center(rr[0], cc[0]))), tuple(map(float, area.cell_center(rr[-1], cc[-1])))]
    inst = prepare(area, starts, 2.5)
    near = nearest_sets(inst.oracle.set_distances(inst.cand.set_nodes), 6)
    start_dist = np.array([inst.oracle.D[np.ix_(s, inst.start_nodes)].min() for s in inst.cand.set_nodes])
    return inst, near, order_by_distance(start_dist)


@pytest.mark.parametrize("alpha", [1.0, 0.0])
def test_every_set_placed_once_with_exact_costs(instance, alpha):
    inst, near, order = instance
    rg = inst.route_graph
    states = construct(rg, 2, alpha=alpha, near=near, order=order)
    assert sorted(x for s in states for x in s.seq) == list(range(len(inst.cover)))
    for vi, s in enumerate(states):
        assert s.cost == pytest.approx(rg.cost(vi, s.seq), abs=1e-4)


def test_warm_routes_are_kept_in_order(instance):
    inst, near, order = instance
    seeded = [[order[-1], order[-2]], []]
    states = construct(inst.route_graph, 2, alpha=1.0, near=near, order=order, routes=seeded)
    seq = states[0].seq
    assert seq.index(order[-1]) < seq.index(order[-2])
    assert sorted(x for s in states for x in s.seq) == list(range(len(inst.cover)))


def test_greedy_is_no_worse_than_one_route_in_insertion_order(instance):
    inst, near, order = instance
    rg = inst.route_graph
    states = construct(rg, 2, alpha=1.0, near=near, order=order)
    naive = objective([rg.cost(0, order), rg.cost(1, [])], 1.0)
    assert objective([s.cost for s in states], 1.0) <= naive
