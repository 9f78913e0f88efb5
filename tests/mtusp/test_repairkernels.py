"""The repair's compiled insertion and viewer counts against the scores and the view table written out."""

import numpy as np
import pytest

from mtusp import repairkernels
from tests.mtusp.viewstates import shuffled_state as _state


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
        ci, ei = repairkernels.insert_best(D, cand, prev, nxt, route, st.lengths, gain, 1.0, 5.0, noise, rand)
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
    got = repairkernels.ownless(table.indptr, table.indices, st.count, qs)
    assert got.tolist() == [len(st.own(int(q))) == 0 for q in qs]
    targets = np.flatnonzero(np.random.default_rng(5).random(len(table.target_cells)) < 0.1)
    gain = np.zeros(prob.k, dtype=np.int64)
    repairkernels.count_viewers(table.viewers_indptr, table.viewers, targets, gain, 1)
    assert gain.tolist() == table.dense[:, targets].sum(axis=1).tolist()
    repairkernels.count_viewers(table.viewers_indptr, table.viewers, targets, gain, -1)
    assert not gain.any()
