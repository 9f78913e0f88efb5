"""The paper's Tabu search: its permutation encoding and the search's contract."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mtusp
from mtusp.objective import objective
from mtusp.paper import PaperConfig, decode, encode, paper_tabu
from mtusp.planner import prepare
from mtusp.stop import MaxIterations


def test_decode_by_hand():
    # M = 4 sets (0..3), N = 2 vehicles (ids 4, 5); read cyclically from the first vehicle id
    assert decode([4, 0, 1, 5, 2, 3], 4, 2) == [[0, 1], [2, 3]]
    assert decode([2, 4, 0, 5, 1, 3], 4, 2) == [[0], [1, 3, 2]]  # sets before the first id belong to the last
    assert decode([4, 5, 0, 1, 2, 3], 4, 2) == [[], [0, 1, 2, 3]]


@settings(deadline=None)
@given(st.integers(1, 6).flatmap(lambda n: st.tuples(st.just(n), st.permutations(range(7 + n)))))
def test_encode_decode_round_trip(case):
    n, perm = case
    m = 7
    routes = decode(list(perm), m, n)
    assert sorted(x for r in routes for x in r) == list(range(m))
    assert decode(encode(routes, m), m, n) == routes


@pytest.mark.parametrize("alpha", [1.0, 0.5])
def test_search_keeps_a_partition_and_never_gets_worse(alpha):
    area = mtusp.random_area((10, 10), 0.2, seed=6)
    rr, cc = np.nonzero(area.free)
    starts = [tuple(map(float, area.cell_center(rr[0], cc[0]))), tuple(map(float, area.cell_center(rr[-1], cc[-1])))]
    inst = prepare(area, starts, 2.5, method="paper")
    rg, m = inst.route_graph, len(inst.cover)
    routes = [list(range(0, m, 2)), list(range(1, m, 2))]
    key0 = objective([rg.cost(vi, r) for vi, r in enumerate(routes)], alpha)
    res = paper_tabu(rg, routes, alpha=alpha, rng=np.random.default_rng(1), stop=MaxIterations(40),
                     config=PaperConfig(sample=16))
    assert res.iterations == 40
    assert sorted(x for r in res.routes for x in r) == list(range(m))
    assert res.objective <= key0[0] + 1e-9
    for vi, r in enumerate(res.routes):
        assert res.costs[vi] == pytest.approx(rg.cost(vi, list(r)), abs=1e-4)


def test_config_is_checked():
    with pytest.raises(ValueError, match="sample"):
        PaperConfig(sample=0)
    with pytest.raises(TypeError):
        PaperConfig(64)  # type: ignore[misc]
