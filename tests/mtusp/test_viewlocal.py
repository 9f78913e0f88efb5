"""mtusp.viewlocal: the local search's moves keep costs exact and coverage whole, and every kind occurs."""

import numpy as np
import pytest

from mtusp.stop import MaxIterations
from mtusp.viewlocal import LocalSearch
from mtusp.viewsearch import first_routes, search
from tests.mtusp.viewstates import assert_consistent, setup


@pytest.mark.parametrize("finish_at_start", [False, True])
@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_every_local_search_move_keeps_costs_exact_and_coverage_whole(finish_at_start, alpha):
    _, _, _, prob = setup(finish_at_start=finish_at_start, alpha=alpha, n=3)
    rng = np.random.default_rng(4)
    st = first_routes(prob, rng)
    assert_consistent(st)
    ls = LocalSearch(prob, rng)
    before = st.key()
    ls.run(st, lambda: False, sweep=True)
    assert_consistent(st)
    after = st.key()
    assert after <= before
    assert ls.moves > 0  # the greedy first plan is never locally optimal here
    # a local optimum: one more run changes nothing
    st.touched = {q for r in st.routes for q in r}
    st.dirty = set(range(prob.n_vehicles))
    moves = ls.moves
    ls.run(st, lambda: False, sweep=True)
    assert ls.moves == moves and st.key() == after


def test_each_kind_of_move_is_costed_exactly():
    """With ``check`` the local search recomputes the routes after every move and raises if the
    costed key differs; over enough starts and both finishes every kind of move occurs. Starts are
    tried in a fixed order until every kind has occurred, at most 16 of them: an exchange is rare
    (it must beat every relocation of either stop), and which start first shows one depends on the
    search's trajectory (here, numpy 2.4.6 and numba 0.68.1, the first that does is the seventh)."""
    kinds = {}
    expected = {"drop", "2-opt", "2-opt*", "or-opt 1", "exchange", "replace", "replace elsewhere"}
    for seed in range(16):
        for finish_at_start in (False, True):
            _, _, _, prob = setup(n=3, finish_at_start=finish_at_start, R=5.0 + seed % 4)
            rng = np.random.default_rng(seed)
            st = first_routes(prob, rng)
            ls = LocalSearch(prob, rng, check=True)
            search(prob, st, rng=rng, stop=MaxIterations(40), local=ls)  # and after large-neighbourhood steps
            for k, v in ls.kinds.items():
                kinds[k] = kinds.get(k, 0) + v
        if expected <= set(kinds):
            break
    assert expected <= set(kinds), kinds
