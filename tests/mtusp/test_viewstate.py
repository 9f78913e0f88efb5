"""mtusp.viewstate: a state's lengths, counts and records stay exactly those of its routes through every change."""

import numpy as np

from mtusp.viewstate import State, better
from tests.mtusp.viewstates import assert_consistent, setup, shuffled_state


def test_changes_keep_lengths_counts_and_the_key_exact():
    prob, st = shuffled_state(7)
    other = st.copy()
    q = st.routes[0][0]
    st.remove(q)
    st.set_route(0, st.routes[0][1:])
    st.add(q)
    st.set_route(1, [q] + st.routes[1])
    fresh = State(prob, st.routes)
    assert np.allclose(st.lengths, fresh.lengths) and (st.count == fresh.count).all()
    assert (st.chosen == fresh.chosen).all()
    assert st.key() == fresh.key()                           # against routes measured afresh
    assert st.where(q) == (1, 1)
    assert 0 in st.dirty and 1 in st.dirty and q in st.touched
    assert_consistent(st)
    assert other.routes[0][0] == q and other.where(q) == (0, 1)  # the copy did not change


def test_records_are_the_routes_as_the_kernels_read_them():
    prob, st = shuffled_state(8)
    routes, views = st.records()
    for v in range(prob.n_vehicles):
        assert routes.seqs[routes.seq_start[v]:routes.seq_start[v + 1]].tolist() == st.seq(v)
    for q in (q for r in st.routes for q in r):
        a, i = st.where(q)
        assert (routes.route_of[q], routes.pos_of[q]) == (a, i) and st.seq(a)[i] == q
    prev, nxt, route, pos = routes.prev, routes.nxt, routes.route, routes.pos
    assert all(st.seq(route[e])[pos[e] - 1] == prev[e] and st.seq(route[e])[pos[e]] == nxt[e] for e in range(len(prev)))
    assert routes.total == float(st.lengths.sum()) and routes.alpha == prob.alpha
    assert views.count is st.count and views.chosen is st.chosen


def test_better_compares_by_the_key_within_a_tolerance():
    assert better((1.0, 5.0), (2.0, 1.0))
    assert better((1.0, 4.0), (1.0, 5.0))  # equal F: the shorter total
    assert not better((1.0 + 1e-12, 4.0), (1.0, 4.0 + 1e-12))
    assert not better((2.0, 1.0), (1.0, 5.0))


def test_a_problem_starts_and_ends_where_its_finish_says():
    for finish_at_start in (False, True):
        _, _, _, prob = setup(n=2, finish_at_start=finish_at_start)
        assert prob.start(1) == prob.k + 1
        assert prob.end(1) == (prob.k + 1 if finish_at_start else prob.k + 2)
