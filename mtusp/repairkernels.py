"""Compiled inner loops of the viewpoint search's coverage counting (:mod:`mtusp.viewsearch`): the
repair's insertion, the viewer counts it keeps and the drop filter.

Kernels of :mod:`mtusp.jit`, in the same order of operations and with the same tie-breaking as the
array version they replace (a seeded, iteration-bound search gives the same plan bit for bit).
"""

from __future__ import annotations

import numpy as np

from mtusp.jit import kernel, warmer


@kernel
def insert_best(D, cand, prev, nxt, route, lengths, gain, alpha, stop_cost, noise, rand):
    """The repair's choice: the (candidate, edge) of least (detour + stop cost) per newly seen target,
    the makespan's growth penalised; ``rand`` (candidates x edges, uniform) scales by ``1 + noise * rand``."""
    worst = lengths.max()
    best, bc, be = np.inf, 0, 0
    for c in range(len(cand)):
        x = cand[c]
        g = gain[x]
        for e in range(len(prev)):
            ins = D[x, prev[e]] + D[x, nxt[e]] - D[prev[e], nxt[e]]
            new_len = lengths[route[e]] + ins
            over = max(new_len - worst, 0.0)
            cost = (over + 0.25 * ins if alpha >= 0.5 else ins) + stop_cost
            score = cost / g
            if noise > 0:
                score = score * (1.0 + noise * rand[c, e])
            if score < best:
                best, bc, be = score, c, e
    return bc, be


@kernel
def ownless(indptr, indices, count, qs):
    """For each viewpoint of ``qs``: does every target it sees have another viewer (count at least 2)?"""
    out = np.ones(len(qs), dtype=np.bool_)
    for t in range(len(qs)):
        q = qs[t]
        for u in range(indptr[q], indptr[q + 1]):
            if count[indices[u]] < 2:
                out[t] = False
                break
    return out


@kernel
def count_viewers(viewers_indptr, viewers, targets, gain, sign):
    """``gain[c] += sign`` for each of ``targets`` that candidate c sees (``viewers``: CSR over targets)."""
    for t in targets:
        for u in range(viewers_indptr[t], viewers_indptr[t + 1]):
            gain[viewers[u]] += sign


@warmer
def _warm() -> None:
    """Compile (or load) these kernels with the argument types the search passes."""
    D, lengths = np.zeros((4, 4)), np.zeros(1)
    i64, one = np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64)
    insert_best(D, one, i64 + 2, i64 + 3, i64, lengths, np.ones(4, dtype=np.int64), 1.0, 1.0, 0.3, np.zeros((1, 1)))
    ownless(np.array([0, 1], dtype=np.int64), i64, np.ones(1, dtype=np.int32), i64)
    count_viewers(np.array([0, 1], dtype=np.int64), i64, i64, np.zeros(4, dtype=np.int64), 1)
