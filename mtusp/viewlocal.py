"""The viewpoint search's local search: improving moves until none is left (the default method).

Every move keeps each target seen and is costed exactly on the distance matrix:

- **drop** a viewpoint that owns no cell;
- **replace** a viewpoint by a candidate that sees all its own cells, in its
  place or anywhere in any route;
- **relocate** a stretch of 1-3 viewpoints (or-opt, either direction) to any
  place in any route;
- **exchange** two viewpoints of different routes;
- **2-opt** within a route, and **2-opt*** (tail exchange) between two routes
  (free finish).

Moves apply by the key (F, total). Their costing is compiled (:mod:`mtusp.kernels`); this module
applies the moves to the :class:`~mtusp.viewstate.State`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from mtusp import kernels, repairkernels
from mtusp.viewstate import EPS, State, ViewProblem, better, key_of

_SCAN = 32  # viewpoints the local search scans between two looks at its stop


class LocalSearch:
    """Improving moves until none is left (or the stop says so)."""

    def __init__(self, prob: ViewProblem, rng: np.random.Generator, *, check: bool = False) -> None:
        """``check``: after every move, recompute the routes and compare with the costed key (tests)."""
        self.prob, self.rng, self.D = prob, rng, prob.D
        self.moves = 0
        self.kinds: dict[str, int] = {}
        self.check = check

    def _applied(self, st: State, kind: str, predicted: tuple[float, float]) -> None:
        self.moves += 1
        self.kinds[kind] = self.kinds.get(kind, 0) + 1
        if self.check:
            fresh = State(self.prob, st.routes)
            actual = fresh.key()
            if not (np.allclose(fresh.lengths, st.lengths, atol=1e-6) and abs(actual[0] - predicted[0]) < 1e-6
                    and abs(actual[1] - predicted[1]) < 1e-6):
                raise AssertionError(f"{kind}: costed {predicted}, recomputed {actual}")

    def run(self, st: State, stop: Callable[[], bool], rounds: int = 10_000, sweep: bool = False) -> None:
        """Improve ``st`` until no move improves it (or ``rounds`` rounds); moves start from the routes and
        viewpoints changed since the last round. With ``sweep``, an empty queue is refilled with every
        viewpoint until a whole pass finds nothing: a local optimum of every move."""
        self._drops(st)  # cheap, and a plan cut short by the deadline keeps no redundant stop
        for _ in range(rounds):
            if stop():
                return
            if not (st.dirty or st.touched):
                if not sweep:
                    return
                moves = self.moves
                st.dirty = set(range(self.prob.n_vehicles))
                st.touched = {q for r in st.routes for q in r}
                self._round(st, stop)
                if self.moves == moves:
                    return
                continue
            self._round(st, stop)

    def _round(self, st: State, stop: Callable[[], bool]) -> None:
        look = sorted(st.dirty)
        st.dirty = set()
        self._drops(st)
        for v in look:
            self._two_opt(st, v)
        if not self.prob.finish_at_start:
            self._tails(st, look)
        points = sorted(st.touched)
        st.touched = set()
        self.rng.shuffle(points)
        qs = np.array(points, dtype=np.int64)
        t = 0
        while t < len(qs):  # the points in turn; each that has an improving move makes it
            if stop():
                return
            end = min(len(qs), t + _SCAN)
            j, a, i, move = kernels.scan(*st.records(), *st.key(), qs, t, end)
            if j < 0:
                t = end
                continue
            self._apply(st, int(qs[j]), int(a), int(i), move)
            t = j + 1

    def _drops(self, st: State) -> bool:
        changed = False
        table = self.prob.table
        chosen = np.array([q for r in st.routes for q in r], dtype=np.int64)
        # a drop only lowers counts, so a viewpoint with own cells keeps them: only these can go
        maybe = set(chosen[repairkernels.ownless(table.indptr, table.indices, st.count, chosen)].tolist())
        if not maybe:
            return False
        for v in range(self.prob.n_vehicles):
            k = 0
            while k < len(st.routes[v]):
                q = st.routes[v][k]
                if q in maybe and len(st.own(q)) == 0:
                    s = st.seq(v)
                    p, n = s[k], s[k + 2]
                    delta = self.D[p, n] - self.D[p, q] - self.D[q, n]
                    if delta <= EPS:
                        lengths = st.lengths.copy()
                        lengths[v] += delta
                        st.remove(q)
                        st.set_route(v, st.routes[v][:k] + st.routes[v][k + 1:])
                        self._applied(st, "drop", key_of(lengths, self.prob.alpha))
                        changed = True
                        continue
                k += 1
        return changed

    def _two_opt(self, st: State, v: int) -> bool:
        changed = False
        while True:
            s = st._derived().arrays[v]
            if len(s) - 2 < 2:
                return changed
            a, b, delta = kernels.two_opt_best(self.D, s)
            if not delta < -1e-7:
                return changed
            a, b = int(a), int(b)
            r = st.routes[v]
            lengths = st.lengths.copy()
            lengths[v] += delta
            st.set_route(v, r[:a] + r[a:b + 1][::-1] + r[b + 1:])
            self._applied(st, "2-opt", key_of(lengths, self.prob.alpha))
            changed = True

    def _tails(self, st: State, look: list[int]) -> bool:
        """2-opt* between each route of ``look`` and every other: exchange their tails (free finish only)."""
        n = self.prob.n_vehicles
        changed = False
        pairs = sorted({(min(a, b), max(a, b)) for a in look for b in range(n) if b != a})
        for a, b in pairs:
            lay = st._derived()
            rest = np.delete(st.lengths, [a, b])
            rest_max = float(rest.max()) if len(rest) else 0.0
            i, j, f, total = kernels.tails_best(self.D, lay.arrays[a], lay.arrays[b], rest_max, float(rest.sum()),
                                                float(self.prob.alpha))
            key = (float(f), float(total))
            if better(key, st.key()):
                i, j = int(i), int(j)
                ra, rb = st.routes[a], st.routes[b]
                st.set_route(a, ra[:i] + rb[j:])
                st.set_route(b, rb[:j] + ra[i:])
                self._applied(st, "2-opt*", key)
                changed = True
        return changed

    def _apply(self, st: State, q: int, a: int, i: int, move: kernels.Move) -> None:
        """Apply the move :func:`mtusp.kernels.point_best` chose for q (stop i of route a)."""
        kind, k, b, at, node = int(move.kind), int(move.k), int(move.b), int(move.at), int(move.node)
        reverse, key = bool(move.reverse), (float(move.f), float(move.total))
        if kind == kernels.RELOCATE:
            self._relocate(st, a, i, k, b, at, reverse)
            name = f"or-opt {k}"
        elif kind == kernels.EXCHANGE:
            self._exchange(st, q, node)
            name = "exchange"
        elif kind == kernels.REPLACE:
            self._replace(st, a, i, node, a, i)
            name = "replace"
        else:
            self._replace(st, a, i, node, b, at)
            name = "replace elsewhere"
        self._applied(st, name, key)

    # -- the moves, applied to the state --
    @staticmethod
    def _relocate(st: State, a: int, i: int, k: int, b: int, pos: int, reverse: bool) -> None:
        ra = st.routes[a]
        seg = ra[i - 1:i - 1 + k]
        if reverse:
            seg = seg[::-1]
        rest = ra[:i - 1] + ra[i - 1 + k:]
        if b == a:
            at = pos - 1 if pos <= i else pos - 1 - k
            st.set_route(a, rest[:at] + seg + rest[at:])
        else:
            st.set_route(a, rest)
            rb = st.routes[b]
            st.set_route(b, rb[:pos - 1] + seg + rb[pos - 1:])

    @staticmethod
    def _exchange(st: State, x: int, y: int) -> None:
        for v, r in enumerate(st.routes):
            if x in r or y in r:
                st.set_route(v, [y if t == x else x if t == y else t for t in r])

    @staticmethod
    def _replace(st: State, a: int, i: int, q_new: int, b: int, pos: int) -> None:
        ra = st.routes[a]
        q_old = ra[i - 1]
        st.remove(q_old)
        st.add(q_new)
        if b == a and pos == i:  # in place
            st.set_route(a, ra[:i - 1] + [q_new] + ra[i:])
            return
        rest = ra[:i - 1] + ra[i:]
        if b == a:
            at = pos - 1 if pos <= i else pos - 2
            st.set_route(a, rest[:at] + [q_new] + rest[at:])
        else:
            st.set_route(a, rest)
            rb = st.routes[b]
            st.set_route(b, rb[:pos - 1] + [q_new] + rb[pos - 1:])
