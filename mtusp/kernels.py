"""Compiled inner loops of the viewpoint search's local moves (:mod:`mtusp.viewlocal`): their costing.

The search spends its time costing moves: every viewpoint's relocations,
exchanges and replacements, 2-opt and 2-opt* (the repair's insertion is
:mod:`mtusp.repairkernels`). Done with numpy, each costing is some 40 small
array operations whose overhead dwarfs the arithmetic on small and medium maps. These functions do the same
arithmetic in loops compiled by numba, in the same order of operations and
with the same tie-breaking as the array version they replace, so a seeded,
iteration-bound search gives the same plan bit for bit.

They are kernels of :mod:`mtusp.jit` (compiled at the first call, cached on
disk); the other modules' loops are kernels of their own modules.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mtusp.jit import compiled_as, kernel, warmer
from mtusp.objective import weigh

EPS = 1e-9
_weigh = compiled_as(weigh, globals(), "_weigh")  # the objective's F, compiled for the kernels below
BARRED = 1e18  # the cost of a move that is not allowed

# kinds of move :func:`point_best` returns
RELOCATE, EXCHANGE, REPLACE, REPLACE_ELSEWHERE = 0, 1, 2, 3


class Move(NamedTuple):
    """The move :func:`point_best` chose for a viewpoint: its ``kind`` (RELOCATE, EXCHANGE, REPLACE,
    REPLACE_ELSEWHERE), the stretch length ``k`` of a relocation, the route ``b`` and position ``at``
    in b's sequence it goes to, whether the stretch goes ``reverse``, the ``node`` it exchanges with or
    is replaced by, and the key it gives, (``f``, ``total``)."""

    kind: int
    k: int
    b: int
    at: int
    reverse: bool
    node: int
    f: float
    total: float


@kernel
def _others_max(lengths, a):
    """For each route b, the longest route other than a and b (first of equal longest, as argmax gives it)."""
    n = len(lengths)
    out = np.zeros(n)
    if n < 2:
        return out
    first = -1
    for v in range(n):
        if v != a and (first < 0 or lengths[v] > lengths[first]):
            first = v
    for v in range(n):
        out[v] = lengths[first]
    if n > 2:
        second = -1
        for v in range(n):
            if v != a and v != first and (second < 0 or lengths[v] > lengths[second]):
                second = v
        out[first] = lengths[second]
    else:
        out[first] = 0.0
    return out


@kernel
def _key(new_a, b, new_b, a, la, lengths, om, total, alpha):
    """(F, total) of a move that makes route a ``new_a`` long and route b ``new_b`` (b == a: only new_a)."""
    same = b == a
    nb = new_a if same else new_b
    worst = max(om[b], max(new_a, nb))
    tot = total - la + new_a + (0.0 if same else nb - lengths[b])
    return _weigh(worst, tot, alpha), tot


class Routes(NamedTuple):
    """The routes as :func:`point_best` and :func:`scan_points` read them: distances, lengths, the key's
    parts, every route's node sequence (``seqs[seq_start[v]:seq_start[v + 1]]``), each viewpoint's route
    and position (``route_of``, ``pos_of``), every edge a viewpoint can go to (``prev``, ``nxt``,
    ``route``, ``pos``: previous node, next node, route, position of the next) and every stop (``y``,
    ``yb``, ``yp``, ``yn``: node, route, previous node, next node)."""

    D: np.ndarray
    lengths: np.ndarray
    total: float
    alpha: float
    seqs: np.ndarray
    seq_start: np.ndarray
    route_of: np.ndarray
    pos_of: np.ndarray
    prev: np.ndarray
    nxt: np.ndarray
    route: np.ndarray
    pos: np.ndarray
    y: np.ndarray
    yb: np.ndarray
    yp: np.ndarray
    yn: np.ndarray


class Views(NamedTuple):
    """What the viewpoints see: each candidate's nearest candidates (``near``), which are chosen, the dense
    view table (candidate x target), the sparse one (``indices[indptr[q]:indptr[q + 1]]``: q's targets)
    and how many chosen viewpoints see each target (``count``)."""

    near: np.ndarray
    chosen: np.ndarray
    dense: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    count: np.ndarray


@kernel
def _replacements(V, q):
    """The candidates that may replace viewpoint q: those of ``near[q]`` not chosen that see every
    target only q sees."""
    view_q, near_q = V.indices[V.indptr[q]:V.indptr[q + 1]], V.near[q]
    n_own = 0
    own = np.empty(len(view_q), dtype=np.int64)
    for t in range(len(view_q)):
        if V.count[view_q[t]] == 1:
            own[n_own] = view_q[t]
            n_own += 1
    cand = np.empty(len(near_q), dtype=np.int64)
    nc = 0
    for t in range(len(near_q)):
        c = near_q[t]
        if V.chosen[c]:
            continue
        ok = True
        for u in range(n_own):
            if not V.dense[c, own[u]]:
                ok = False
                break
        if ok:
            cand[nc] = c
            nc += 1
    return cand[:nc]


@kernel
def _relocations(R, a, i, s, kk, om, base, fs, tots, reversed_):
    """Cost relocating the stretch ``s[i..i+k-1]`` (k = 1..kk), either direction, to every edge not
    touching it, into ``fs``, ``tots`` from 0 (the better direction into ``reversed_``); how many."""
    D, lengths, prev, nxt, route, pos = R.D, R.lengths, R.prev, R.nxt, R.route, R.pos
    la, width, p, f = lengths[a], len(prev), s[i - 1], s[i]
    inner = np.zeros(3)  # the stretch's own length, for k = 1, 2, 3
    if kk >= 2:
        inner[1] = D[s[i], s[i + 1]]
    if kk >= 3:
        inner[2] = inner[1] + D[s[i + 1], s[i + 2]]
    j = 0
    for k in range(1, kk + 1):
        lk, nk = s[i + k - 1], s[i + k]
        rem = D[p, nk] - D[p, f] - D[lk, nk] - inner[k - 1]
        for e in range(width):
            fwd = D[prev[e], f] + D[lk, nxt[e]] - base[e] + inner[k - 1]
            rev = D[prev[e], lk] + D[f, nxt[e]] - base[e] + inner[k - 1]
            mine = route[e] == a
            reversed_[j] = rev < fwd
            if mine and pos[e] >= i and pos[e] <= i + k:
                ins = BARRED
            else:
                ins = min(fwd, rev)
            fs[j], tots[j] = _key(la + rem + ins if mine else la + rem, route[e], lengths[route[e]] + ins,
                                  a, la, lengths, om, R.total, R.alpha)
            j += 1
    return j


@kernel
def _exchanges(R, a, p, q, n, om, fs, tots, j):
    """Cost exchanging q (between p and n in route a) with every stop of another route, into ``fs``,
    ``tots`` from ``j``; where they end."""
    D, lengths, y, yb, yp, yn = R.D, R.lengths, R.y, R.yb, R.yp, R.yn
    la = lengths[a]
    for t in range(len(y)):
        if yb[t] == a:
            continue
        yy = y[t]
        fs[j], tots[j] = _key(la - D[p, q] - D[q, n] + D[p, yy] + D[yy, n], yb[t],
                              lengths[yb[t]] - D[yp[t], yy] - D[yy, yn[t]] + D[yp[t], q] + D[q, yn[t]],
                              a, la, lengths, om, R.total, R.alpha)
        j += 1
    return j


@kernel
def _replaces(R, a, i, p, q, n, cand, n_else, om, base, fs, tots, j):
    """Cost replacing q (stop i of route a, between p and n) by each of ``cand`` in its place, then (when
    ``n_else``) on every edge not next to q, into ``fs``, ``tots`` from ``j``."""
    D, lengths, prev, nxt, route, pos = R.D, R.lengths, R.prev, R.nxt, R.route, R.pos
    la = lengths[a]
    rem = D[p, n] - D[p, q] - D[q, n]
    for t in range(len(cand)):
        c = cand[t]
        x = la + rem + D[p, c] - D[p, n] + D[c, n]
        fs[j], tots[j] = _key(x, a, x, a, la, lengths, om, R.total, R.alpha)
        j += 1
    if n_else:
        for t in range(len(cand)):
            c = cand[t]
            for e in range(len(prev)):
                if route[e] == a and (pos[e] == i or pos[e] == i + 1):
                    ins = BARRED
                else:
                    ins = D[c, prev[e]] + D[c, nxt[e]] - base[e]
                fs[j], tots[j] = _key(la + rem + ins if route[e] == a else la + rem, route[e],
                                      lengths[route[e]] + ins, a, la, lengths, om, R.total, R.alpha)
                j += 1


@kernel
def _least(fs, tots):
    """The best move: least key F, ties (within EPS) by least total, then the first."""
    lo = fs.min()
    best = -1
    for t in range(len(fs)):
        if fs[t] <= lo + EPS and (best < 0 or tots[t] < tots[best]):
            best = t
    return best


@kernel
def _decode(R, a, i, q, kk, n_other, cand, reversed_, t):
    """Move number ``t`` of :func:`point_best`'s costing as (kind, k, route b, position, reverse, node)."""
    width = len(R.prev)
    kind, k, b, at, reverse, node = RELOCATE, 0, a, i, False, q
    if t < kk * width:
        k, e = t // width + 1, t % width
        b, at, reverse = R.route[e], R.pos[e], reversed_[t]
    else:
        t -= kk * width
        if t < n_other:
            kind = EXCHANGE
            for u in range(len(R.y)):
                if R.yb[u] != a:
                    if t == 0:
                        node, b = R.y[u], R.yb[u]
                        break
                    t -= 1
        else:
            t -= n_other
            if t < len(cand):
                kind, node = REPLACE, cand[t]
            else:
                t -= len(cand)
                kind, node = REPLACE_ELSEWHERE, cand[t // width]
                b, at = R.route[t % width], R.pos[t % width]
    return kind, k, b, at, reverse, node


@kernel
def point_best(R, V, a, i, q):
    """The best move of viewpoint ``q``, stop ``i`` of route ``a`` (:class:`Routes`, :class:`Views`).

    Moves, in this order (ties go to the least total, then the first):
    relocate the stretch ``s[i..i+k-1]`` of a's sequence s (k = 1..3), either
    direction, to any edge not touching it; exchange q with a stop of another
    route; replace q by a candidate of ``near[q]`` not chosen that sees every
    target only q sees, in its place or on any edge not next to q.

    Returns the :class:`Move`.
    """
    s = R.seqs[R.seq_start[a]:R.seq_start[a + 1]]
    route, pos, yb = R.route, R.pos, R.yb
    width = len(R.prev)
    kk = min(3, len(s) - 1 - i)
    p, n = s[i - 1], s[i + 1]
    cand = _replacements(V, q)
    nc = len(cand)
    n_other = 0
    for t in range(len(yb)):
        if yb[t] != a:
            n_other += 1
    any_apart = False
    for e in range(width):
        if not (route[e] == a and (pos[e] == i or pos[e] == i + 1)):
            any_apart = True
            break
    n_else = nc * width if (nc > 0 and any_apart) else 0
    om = _others_max(R.lengths, a)
    fs = np.empty(kk * width + n_other + nc + n_else)
    tots = np.empty(len(fs))
    reversed_ = np.zeros(kk * width, dtype=np.bool_)  # a relocation's better direction
    base = np.empty(width)  # each edge's own length
    for e in range(width):
        base[e] = R.D[R.prev[e], R.nxt[e]]
    j = _relocations(R, a, i, s, kk, om, base, fs, tots, reversed_)
    j = _exchanges(R, a, p, q, n, om, fs, tots, j)
    _replaces(R, a, i, p, q, n, cand, n_else, om, base, fs, tots, j)
    best = _least(fs, tots)
    kind, k, b, at, reverse, node = _decode(R, a, i, q, kk, n_other, cand, reversed_, best)
    return Move(kind, k, b, at, reverse, node, fs[best], tots[best])


def scan(R: Routes, V: Views, cur_f: float, cur_total: float, qs: np.ndarray, start: int, stop: int) -> tuple:
    """:func:`scan_points` on the two records, which go in as plain tuples (numba types those in C; a
    NamedTuple argument costs some microseconds more a call, and the search makes thousands)."""
    return scan_points(tuple(R), tuple(V), cur_f, cur_total, qs, start, stop)


@kernel
def scan_points(routes, views, cur_f, cur_total, qs, start, stop):
    """The first viewpoint of ``qs[start:stop]`` (chosen ones only) whose best move (:func:`point_best`)
    improves the key ``(cur_f, cur_total)``: (its index in ``qs``, route, position, point_best's
    :class:`Move`), or index -1. ``routes``, ``views``: the fields of :class:`Routes`, :class:`Views` in order."""
    R, V = Routes(*routes), Views(*views)
    for t in range(start, stop):
        q = qs[t]
        if not V.chosen[q]:
            continue
        a, i = R.route_of[q], R.pos_of[q]
        move = point_best(R, V, a, i, q)
        if move.f < cur_f - EPS or (move.f <= cur_f + EPS and move.total < cur_total - EPS):
            return t, a, i, move
    return -1, 0, 0, Move(RELOCATE, 0, 0, 0, False, 0, 0.0, 0.0)


@kernel
def two_opt_best(D, s):
    """The best reversal of a route's stops (sequence ``s``: start, stops, end): the first least
    ``(a, b, delta)``, reversing stops ``a..b`` (0-based, ``a < b``)."""
    m = len(s) - 2
    best, ba, bb = np.inf, 0, 0
    for a in range(m):
        for b in range(a + 1, m):
            d = D[s[a], s[b + 1]] + D[s[a + 1], s[b + 2]] - D[s[a], s[a + 1]] - D[s[b + 1], s[b + 2]]
            if d < best:
                best, ba, bb = d, a, b
    return ba, bb, best


@kernel
def tails_best(D, sa, sb, rest_max, rest_sum, alpha):
    """The best exchange of two routes' tails (free finish): cut ``sa`` after node i and ``sb`` after
    node j, then ``sa[:i + 1] + sb[j + 1:]`` and ``sb[:j + 1] + sa[i + 1:]``; the other routes' longest
    and sum given. Returns (i, j, key F, key total): the least F, ties by the least total, then the first."""
    na_, nb_ = len(sa), len(sb)
    pre_a = np.zeros(na_)
    for t in range(1, na_):
        pre_a[t] = pre_a[t - 1] + D[sa[t - 1], sa[t]]
    pre_b = np.zeros(nb_)
    for t in range(1, nb_):
        pre_b[t] = pre_b[t - 1] + D[sb[t - 1], sb[t]]
    fs = np.empty((na_ - 1, nb_ - 1))
    tots = np.empty((na_ - 1, nb_ - 1))
    lo = np.inf
    for i in range(na_ - 1):
        for j in range(nb_ - 1):
            x = pre_a[i] + D[sa[i], sb[j + 1]] + (pre_b[nb_ - 1] - pre_b[j + 1])
            y = pre_b[j] + D[sb[j], sa[i + 1]] + (pre_a[na_ - 1] - pre_a[i + 1])
            worst = max(rest_max, max(x, y))
            tot = rest_sum + x + y
            fv = _weigh(worst, tot, alpha)
            fs[i, j] = fv
            tots[i, j] = tot
            if fv < lo:
                lo = fv
    bi, bj = -1, -1
    for i in range(na_ - 1):
        for j in range(nb_ - 1):
            if fs[i, j] <= lo + EPS and (bi < 0 or tots[i, j] < tots[bi, bj]):
                bi, bj = i, j
    return bi, bj, fs[bi, bj], tots[bi, bj]


@warmer
def _warm() -> None:
    """Compile (or load) these kernels with the argument types the search passes."""
    D = np.zeros((4, 4))
    i64, one = np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64)
    s = np.array([2, 0, 3], dtype=np.int64)
    lengths = np.zeros(1)
    routes = Routes(D, lengths, 0.0, 1.0, s, np.array([0, 3], dtype=np.int64), i64, one, i64 + 2, one - 1, i64, one,
                    i64, i64, i64 + 2, i64 + 3)
    views = Views(np.ones((4, 1), dtype=np.int64), np.zeros(4, dtype=np.bool_), np.ones((4, 1), dtype=np.bool_),
                  np.array([0, 1], dtype=np.int64), i64, np.ones(1, dtype=np.int32))
    point_best(routes, views, 0, 1, 0)
    scan(routes, views, 0.0, 0.0, i64, 0, 1)
    two_opt_best(D, np.array([2, 0, 1, 3], dtype=np.int64))
    tails_best(D, s, s, 0.0, 0.0, 1.0)
