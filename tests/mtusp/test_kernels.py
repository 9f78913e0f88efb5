"""The compiled move costing picks the best move: each kernel against every move applied and re-measured."""

import numpy as np
import pytest

import mtusp
from mtusp import kernels
from mtusp.grid import reachable_mask
from mtusp.viewsearch import LocalSearch, State, first_routes
from mtusp.viewsetup import prepare_views, problem


def _state(seed, n=3, finish_at_start=False, alpha=1.0, R=6.0):
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    free = np.argwhere(area.free)
    cells = [tuple(int(v) for v in free[k]) for k in np.linspace(0, len(free) - 1, n).astype(int)]
    starts = [tuple(float(v) for v in area.cell_center(r, c)) for r, c in cells]
    reach = reachable_mask(area, cells)
    inst = prepare_views(area, reach, R, deadline=None)
    prob, _ = problem(inst, cells, starts, targets=reach, alpha=alpha, finish_at_start=finish_at_start)
    rng = np.random.default_rng(seed)
    st = first_routes(prob, rng)
    # shuffle the routes, so that there are moves to find
    st = State(prob, [list(rng.permutation(r)) for r in st.routes])
    return prob, st


def _measured(prob, routes):
    return State(prob, routes).key()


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
                    measure(lambda t, k=k, b=b, pos=pos, rev=rev: LocalSearch._relocate_action(t, a, i, k, b, pos, rev)())
    for b in range(prob.n_vehicles):
        if b != a:
            for y in st.routes[b]:
                measure(lambda t, y=y: LocalSearch._exchange_action(t, q, y)())
    for c in cands:
        measure(lambda t, c=c: LocalSearch._replace_action(t, a, i, c, a, i)())
        for b in range(prob.n_vehicles):
            for pos in range(1, len(st.seq(b))):
                if b == a and pos in (i, i + 1):
                    continue
                measure(lambda t, c=c, b=b, pos=pos: LocalSearch._replace_action(t, a, i, c, b, pos)())
    return min(keys)


@pytest.mark.parametrize("seed,finish_at_start,alpha", [(0, False, 1.0), (1, True, 1.0), (2, False, 0.5)])
def test_point_best_finds_the_least_key_of_every_move(seed, finish_at_start, alpha):
    prob, st = _state(seed, finish_at_start=finish_at_start, alpha=alpha)
    table = prob.table
    lay = st._derived()
    rng = np.random.default_rng(seed)
    points = [q for r in st.routes for q in r]
    for q in rng.choice(points, size=min(6, len(points)), replace=False):
        q = int(q)
        a, i = st.where(q)
        got = kernels.point_best(prob.D, st.lengths, float(st.lengths.sum()), float(prob.alpha), a, i,
                                 lay.arrays[a], q, *lay.edges, *lay.stops, prob.near[q], st.chosen, table.dense,
                                 table.indices[table.indptr[q]:table.indptr[q + 1]], st.count)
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


def test_insert_best_is_the_least_score_of_every_candidate_and_edge():
    prob, st = _state(4)
    D = prob.D
    prev, nxt, route, _ = st.edges()
    rng = np.random.default_rng(4)
    gain = rng.integers(0, 5, size=prob.k).astype(np.int64)
    cand = np.flatnonzero(gain > 0)
    rand = rng.random((len(cand), len(prev)))
    worst = st.lengths.max()
    for noise in (0.0, 0.3):
        ci, ei = kernels.insert_best(D, cand, prev, nxt, route, st.lengths, gain, 1.0, 5.0, noise, rand)
        score = {}
        for c in range(len(cand)):
            for e in range(len(prev)):
                x = int(cand[c])
                ins = D[x, prev[e]] + D[x, nxt[e]] - D[prev[e], nxt[e]]
                over = max(st.lengths[route[e]] + ins - worst, 0.0)
                score[c, e] = (over + 0.25 * ins + 5.0) / gain[x] * (1.0 + noise * rand[c, e])
        assert score[ci, ei] == pytest.approx(min(score.values()), rel=1e-12)


def test_ownless_and_count_viewers_agree_with_the_view_table():
    prob, st = _state(5)
    table = prob.table
    qs = np.array([q for r in st.routes for q in r], dtype=np.int64)
    got = kernels.ownless(table.indptr, table.indices, st.count, qs)
    assert got.tolist() == [len(st.own(int(q))) == 0 for q in qs]
    targets = np.flatnonzero(np.random.default_rng(5).random(len(table.target_cells)) < 0.1)
    gain = np.zeros(prob.k, dtype=np.int64)
    kernels.count_viewers(table.viewers_indptr, table.viewers, targets, gain, 1)
    assert gain.tolist() == table.dense[:, targets].sum(axis=1).tolist()
    kernels.count_viewers(table.viewers_indptr, table.viewers, targets, gain, -1)
    assert not gain.any()



def test_scan_points_stops_at_the_first_viewpoint_with_an_improving_move():
    prob, st = _state(6)
    table = prob.table
    lay = st._derived()
    qs = np.array([q for r in st.routes for q in r][::-1] + [int(np.flatnonzero(~st.chosen)[0])], dtype=np.int64)
    key = st.key()

    def improves(q):
        a, i = st.where(int(q))
        got = kernels.point_best(prob.D, st.lengths, float(st.lengths.sum()), float(prob.alpha), a, i,
                                 lay.arrays[a], int(q), *lay.edges, *lay.stops, prob.near[q], st.chosen, table.dense,
                                 table.indices[table.indptr[q]:table.indptr[q + 1]], st.count)
        f, total = got[6], got[7]
        return f < key[0] - 1e-9 or (f <= key[0] + 1e-9 and total < key[1] - 1e-9)

    for start in (0, len(qs) // 2):
        hit = kernels.scan_points(prob.D, st.lengths, float(st.lengths.sum()), float(prob.alpha), *key, qs, start,
                                  len(qs), *lay.flat, *lay.positions, *lay.edges, *lay.stops, prob.near, st.chosen,
                                  table.dense, table.indptr, table.indices, st.count)
        want = next((t for t in range(start, len(qs)) if st.chosen[qs[t]] and improves(qs[t])), -1)
        assert hit[0] == want
        assert want >= 0  # the shuffled routes leave moves to find
        assert (hit[1], hit[2]) == st.where(int(qs[want]))

