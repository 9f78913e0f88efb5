"""The Tabu search's moves, one by one: each move's costed change equals a recomputation after it is made."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mtusp
from mtusp.construct import nearest_sets
from mtusp.objective import objective
from mtusp.planner import prepare
from mtusp.stop import MaxIterations
from mtusp.tabu import (Exchange, Placement, Relocate, Reverse, ReversedPair, Solution, TabuConfig, exchange,
                        is_admissible, neighbourhood, relocations, reverse, tabu_search)


@pytest.fixture(scope="module")
def instance():
    area = mtusp.random_area((12, 12), 0.2, seed=4)
    rr, cc = np.nonzero(area.free)
    starts = [tuple(map(float, area.cell_center(rr[0], cc[0]))), tuple(map(float, area.cell_center(rr[-1], cc[-1])))]
    inst = prepare(area, starts, 2.5)
    assert len(inst.cover) >= 8  # enough sets for every kind of move
    near = nearest_sets(inst.oracle.set_distances(inst.cand.set_nodes), 6)
    return inst, near


def _solution(inst, seed: int) -> Solution:
    """A random assignment and order of all the sets over the two vehicles."""
    rng = np.random.default_rng(seed)
    m = len(inst.cover)
    order = [int(x) for x in rng.permutation(m)]
    cut = int(rng.integers(1, m))
    rg = inst.route_graph
    return Solution(rg, [rg.build(0, order[:cut]), rg.build(1, order[cut:])])


def _check_exact(inst, sol, move):
    """Make ``move`` and compare its costed change with each route's cost computed from scratch."""
    before = sol.costs
    move.apply(sol)
    changed = dict(move.changes)
    for vi, st_ in enumerate(sol.states):
        fresh = inst.route_graph.cost(vi, st_.seq)
        assert st_.cost == pytest.approx(fresh, abs=1e-4)
        expected = changed.get(vi, before[vi])
        assert expected == pytest.approx(fresh, abs=1e-4), (type(move).__name__, vi)
    # every set still stands exactly once, and the index agrees with the routes
    seen = [x for st_ in sol.states for x in st_.seq]
    assert sorted(seen) == list(range(len(inst.cover)))
    for vi, st_ in enumerate(sol.states):
        for k, x in enumerate(st_.seq):
            assert sol.where[x] == vi and sol.pos[x] == k + 1


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), pick=st.integers(0, 10_000))
def test_relocate_delta_equals_recomputation(instance, seed, pick):
    inst, near = instance
    sol = _solution(inst, seed)
    x = pick % len(inst.cover)
    moves = list(relocations(sol, x, near, None))
    assert moves, "a set can always move to the end of the other route"
    _check_exact(inst, sol, moves[pick % len(moves)])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), pick=st.integers(0, 10_000))
def test_exchange_delta_equals_recomputation(instance, seed, pick):
    inst, near = instance
    sol = _solution(inst, seed)
    moves = [mv for x in range(len(inst.cover)) for y in near[x] for mv in exchange(sol, x, int(y))]
    # with 35 sets over two routes some set has a near set in the other route (so this could fail)
    assert moves, "no exchange between near sets of different routes"
    _check_exact(inst, sol, moves[pick % len(moves)])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), pick=st.integers(0, 10_000))
def test_reverse_delta_equals_recomputation(instance, seed, pick):
    inst, near = instance
    sol = _solution(inst, seed)
    moves = [mv for x in range(len(inst.cover)) for y in near[x] for mv in reverse(sol, x, int(y), 40)]
    assert moves, "no reversal between near sets of one route"  # a route of 35 sets over two has some
    move = moves[pick % len(moves)]
    seq = list(sol.states[move.vi].seq)
    _check_exact(inst, sol, move)
    # the two sets are now neighbours in their route
    new = sol.states[move.vi].seq
    assert abs(new.index(move.x) - new.index(move.y)) == 1
    assert sorted(new) == sorted(seq)


def test_moves_by_hand():
    """Two routes [0, 1, 2] and [3]: what each move does to the sequences."""
    area = mtusp.from_array(np.ones((1, 9), dtype=bool))
    inst = prepare(area, [(0.5, 0.5), (8.5, 0.5)], 1.0)  # nine 1 x 2 or 1 x 1 sets along a corridor
    rg = inst.route_graph
    m = len(inst.cover)
    assert m >= 4
    sol = Solution(rg, [rg.build(0, [0, 1, 2]), rg.build(1, [3])])
    Relocate(1, 0, 1, 1, ()).apply(sol)
    assert [s.seq for s in sol.states] == [[0, 2], [1, 3]]
    Exchange(0, 3, 0, 1, ()).apply(sol)
    assert [s.seq for s in sol.states] == [[3, 2], [1, 0]]
    Reverse(3, 2, 0, 1, 3, ()).apply(sol)
    assert [s.seq for s in sol.states] == [[2, 3], [1, 0]]


def test_one_aspiration_check():
    move = Relocate(5, 0, 1, 1, ((0, 1.0), (1, 2.0)))
    assert move.tabu_attributes() == (Placement(5, 1),)
    tabu = {Placement(5, 1): 10}
    assert not is_admissible(move, (3.0, 3.0), (2.0, 2.0), tabu, it=9)  # tabu, not better than the best
    assert is_admissible(move, (1.0, 3.0), (2.0, 2.0), tabu, it=9)  # tabu, but beats the best
    assert is_admissible(move, (3.0, 3.0), (2.0, 2.0), tabu, it=10)  # tenure over
    rev = Reverse(7, 3, 0, 2, 5, ((0, 1.0),))
    assert rev.tabu_attributes() == (ReversedPair(3, 7),)
    assert ReversedPair(3, 7) != Placement(3, 7)  # attributes of different kinds never collide


def test_neighbourhood_tries_pairs_then_relocations(instance):
    inst, near = instance
    sol = _solution(inst, 1)
    moves = list(neighbourhood(sol, 0, near, None, TabuConfig()))
    kinds = [type(mv).__name__ for mv in moves]
    first_relocate = kinds.index("Relocate")
    assert set(kinds[:first_relocate]) <= {"Exchange", "Reverse"}
    assert set(kinds[first_relocate:]) == {"Relocate"}


@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_search_never_worse_than_its_start_and_reproducible(instance, alpha):
    inst, near = instance
    rg = inst.route_graph
    results = []
    for _ in range(2):
        start = _solution(inst, 7)
        key0 = objective(start.costs, alpha)
        res = tabu_search(rg, start.states, alpha=alpha, near=near, rng=np.random.default_rng(3),
                          stop=MaxIterations(60), config=TabuConfig(restart_after=20))
        assert res.iterations == 60
        assert res.objective <= key0[0] + 1e-9
        assert sorted(x for r in res.routes for x in r) == list(range(len(inst.cover)))
        for vi, r in enumerate(res.routes):
            assert res.costs[vi] == pytest.approx(rg.cost(vi, list(r)), abs=1e-4)
        results.append(res.routes)
    assert results[0] == results[1]


def test_config_is_keyword_only_and_checked():
    with pytest.raises(TypeError):
        TabuConfig(16)  # type: ignore[misc]
    with pytest.raises(ValueError, match="tenure"):
        TabuConfig(tenure=(9, 3))
    with pytest.raises(ValueError, match="focus"):
        TabuConfig(focus=0)


def test_empty_routes_return_at_once(instance):
    inst, near = instance
    rg = inst.route_graph
    res = tabu_search(rg, [rg.build(0, []), rg.build(1, [])], alpha=1.0, near=near, rng=np.random.default_rng(0),
                      stop=MaxIterations(10))
    assert res.routes == ((), ()) and res.iterations == 0 and res.objective == 0.0
    assert not math.isnan(res.objective)
