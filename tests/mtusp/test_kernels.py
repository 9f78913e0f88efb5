"""The compiled local-move costing picks the best move: each kernel against every move applied and re-measured."""

import numpy as np
import pytest

from mtusp import kernels
from mtusp.viewlocal import LocalSearch
from tests.mtusp.viewstates import measured as _measured, shuffled_state as _state


def _brute_point(prob, st, q):
    """Every move of viewpoint q, applied to a copy and measured from scratch: the least key."""
    a, i = st.where(q)
    s = st.seq(a)
    keys = []

    def measure(act):
        trial = st.copy()
        act(trial)
        keys.append(_measured(prob, trial.routes))

    own = set(st.own(q).tolist())
    cands = [int(c) for c in prob.near[q] if not st.chosen[c] and own <= set(prob.table.view(int(c)).tolist())]
    for k in range(1, min(3, len(s) - 1 - i) + 1):
        for b in range(prob.n_vehicles):
            for pos in range(1, len(st.seq(b))):
                if b == a and i <= pos <= i + k:
                    continue
                for rev in (False, True):
                    measure(lambda t, k=k, b=b, pos=pos, rev=rev: LocalSearch._relocate(t, a, i, k, b, pos, rev))
    for b in range(prob.n_vehicles):
        if b != a:
            for y in st.routes[b]:
                measure(lambda t, y=y: LocalSearch._exchange(t, q, y))
    for c in cands:
        measure(lambda t, c=c: LocalSearch._replace(t, a, i, c, a, i))
        for b in range(prob.n_vehicles):
            for pos in range(1, len(st.seq(b))):
                if b == a and pos in (i, i + 1):
                    continue
                measure(lambda t, c=c, b=b, pos=pos: LocalSearch._replace(t, a, i, c, b, pos))
    return min(keys)


@pytest.mark.parametrize("seed,finish_at_start,alpha", [(0, False, 1.0), (1, True, 1.0), (2, False, 0.5)])
def test_point_best_finds_the_least_key_of_every_move(seed, finish_at_start, alpha):
    prob, st = _state(seed, finish_at_start=finish_at_start, alpha=alpha)
    records = st.records()
    rng = np.random.default_rng(seed)
    points = [q for r in st.routes for q in r]
    for q in rng.choice(points, size=min(6, len(points)), replace=False):
        q = int(q)
        a, i = st.where(q)
        got = kernels.point_best(*records, a, i, q)
        want = _brute_point(prob, st, q)
        assert got[6] == pytest.approx(want[0], abs=1e-6), (q, got, want)
        if got[6] == pytest.approx(want[0], abs=1e-9):
            assert got[7] == pytest.approx(want[1], abs=1e-6)


def test_two_opt_and_tails_find_the_best_reversal_and_tail_exchange():
    prob, st = _state(3)
    D = prob.D
    for v in range(prob.n_vehicles):
        s = np.array(st.seq(v))
        a, b, delta = kernels.two_opt_best(D, s)
        r = st.routes[v]
        best = min(_measured(prob, [r[:x] + r[x:y + 1][::-1] + r[y + 1:] if w == v else st.routes[w]
                                    for w in range(prob.n_vehicles)])[1]
                   for x in range(len(r)) for y in range(x + 1, len(r)))
        assert st.lengths.sum() + delta == pytest.approx(best, abs=1e-6)
    ra, rb = st.routes[0], st.routes[1]
    rest = st.lengths[2:]
    i, j, f, total = kernels.tails_best(D, np.array(st.seq(0)), np.array(st.seq(1)), float(rest.max()),
                                        float(rest.sum()), 1.0)
    keys = [_measured(prob, [ra[:x] + rb[y:], rb[:y] + ra[x:]] + st.routes[2:])
            for x in range(len(ra) + 1) for y in range(len(rb) + 1)]
    assert (f, total) == pytest.approx(min(keys), abs=1e-6)
    assert _measured(prob, [ra[:i] + rb[j:], rb[:j] + ra[i:]] + st.routes[2:]) == pytest.approx((f, total), abs=1e-6)


def test_scan_points_stops_at_the_first_viewpoint_with_an_improving_move():
    prob, st = _state(6)
    records = st.records()
    qs = np.array([q for r in st.routes for q in r][::-1] + [int(np.flatnonzero(~st.chosen)[0])], dtype=np.int64)
    key = st.key()

    def improves(q):
        a, i = st.where(int(q))
        got = kernels.point_best(*records, a, i, int(q))
        f, total = got[6], got[7]
        return f < key[0] - 1e-9 or (f <= key[0] + 1e-9 and total < key[1] - 1e-9)

    for start in (0, len(qs) // 2):
        hit = kernels.scan(*records, *key, qs, start, len(qs))
        want = next((t for t in range(start, len(qs)) if st.chosen[qs[t]] and improves(qs[t])), -1)
        assert hit[0] == want
        assert want >= 0  # the shuffled routes leave moves to find
        assert (hit[1], hit[2]) == st.where(int(qs[want]))

