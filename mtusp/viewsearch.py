"""Coverage-aware search over viewpoints and routes (the default method).

The solution is a route of candidate viewpoints per vehicle; a per-target
count of how many chosen viewpoints (and starts) see each cell says which
cells a viewpoint alone sees (its *own* cells). Every move keeps each target
seen, and every move is costed exactly on the distance matrix:

- **drop** a viewpoint that owns no cell;
- **replace** a viewpoint by a candidate that sees all its own cells, in its
  place or anywhere in any route;
- **relocate** a stretch of 1-3 viewpoints (or-opt, either direction) to any
  place in any route;
- **exchange** two viewpoints of different routes;
- **2-opt** within a route, and **2-opt*** (tail exchange) between two routes
  (free finish).

The local search applies improving moves (by the key (F, total)) until none
is left. Around it runs a large-neighbourhood search: remove the viewpoints
nearest a random viewpoint of the longest route, repair the lost coverage
greedily (the candidate of least detour per newly seen cell, makespan
penalised), search locally again; keep the best. The first plan is the same
repair from empty routes: a greedy set cover weighted by detour.

Distances are the dense matrix ``D`` over candidates, depots and a free-end
node (distance 0 to and from everything). The costing of moves and
insertions is compiled (:mod:`mtusp.kernels`); this module keeps the state
and applies the moves.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from mtusp import kernels, repairkernels
from mtusp.objective import weigh
from mtusp.stop import StoppingCriterion
from mtusp.viewpoints import ViewTable

log = logging.getLogger(__name__)

_EPS = 1e-9
_NO_RAND = np.zeros((0, 0))  # the repair's noise when it has none
_SCAN = 32  # viewpoints the local search scans between two looks at its stop


@dataclass(frozen=True, kw_only=True)
class SearchConfig:
    """Settings of :func:`search` (the defaults are those the benchmarks use)."""

    destroy: tuple[int, int] = (2, 8)  # viewpoints removed per large-neighbourhood step (range)
    restart_after: int = 60  # steps without a new best before going back to the best
    accept_worse: float = 0.003  # a step may worsen the current makespan by this share
    rounds: int = 4  # local-search rounds after each large-neighbourhood step
    kick_every: int = 2  # every k-th restart from the best is a kick: a large share of it removed, repaired
    kick_share: tuple[float, float] = (0.2, 0.4)  # share of the viewpoints a kick removes (range)

    def __post_init__(self) -> None:
        if not 1 <= self.destroy[0] <= self.destroy[1]:
            raise ValueError(f"destroy = {self.destroy} must be a range 1 <= low <= high")
        if self.restart_after < 1:
            raise ValueError(f"restart_after = {self.restart_after} must be at least 1")
        if self.kick_every < 0 or not 0 < self.kick_share[0] <= self.kick_share[1] <= 1:
            raise ValueError(f"kick_every = {self.kick_every} must be >= 0 (0: no kicks) and kick_share = "
                             f"{self.kick_share} a range 0 < low <= high <= 1")


@dataclass(frozen=True, kw_only=True)
class ViewProblem:
    """Everything the search needs: distances, views, what the starts see, the objective."""

    D: np.ndarray  # (K + N + 1)^2 metres; K + v: depot of vehicle v; K + N: the free end
    table: ViewTable
    n_vehicles: int
    finish_at_start: bool
    fixed_count: np.ndarray  # (T,) how many starts see each target
    alpha: float
    stop_cost_m: float  # the repair's fixed cost of one more stop (favours viewpoints that see much)
    near: np.ndarray  # (K, M) each candidate's nearest candidates (by D), the replacements tried

    @property
    def k(self) -> int:
        return self.table.n

    def start(self, v: int) -> int:
        return self.k + v

    def end(self, v: int) -> int:
        return self.k + v if self.finish_at_start else self.k + self.n_vehicles


@dataclass(frozen=True)
class ViewResult:
    """The best routes found (candidate ids per vehicle), their lengths and the work done."""

    routes: tuple[tuple[int, ...], ...]
    lengths: tuple[float, ...]
    objective: float
    iterations: int
    improvements: int
    moves: int


def key_of(lengths, alpha: float) -> tuple[float, float]:
    """The comparison key (F, total) of routes of ``lengths`` (an array, summed as numpy sums)."""
    total = float(np.sum(lengths))
    worst = float(np.max(lengths)) if len(lengths) else 0.0
    return weigh(worst, total, alpha), total


def _better(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] < b[0] - _EPS or (a[0] <= b[0] + _EPS and a[1] < b[1] - _EPS)


class _Layout:
    """What the local search reads off the routes, built (each part when first asked) once per change of them."""

    def __init__(self, arrays: list[np.ndarray], k: int) -> None:
        self.arrays = arrays  # each route's node sequence (start, stops, end)
        self.k = k  # candidates (a stop is one of them)
        self._lens = np.array([len(s) for s in arrays], dtype=np.int64)

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """prev, next, route, position of next."""
        arrays, lens = self.arrays, self._lens
        prev = np.concatenate([s[:-1] for s in arrays])
        nxt = np.concatenate([s[1:] for s in arrays])
        route = np.repeat(np.arange(len(arrays), dtype=np.int64), lens - 1)
        pos = _positions(lens - 1, 1)
        return prev, nxt, route, pos

    @cached_property
    def stops(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """node, route, prev, next of each viewpoint."""
        # stop t of a seq (neither the start nor the end) sits between seq[t - 1] and seq[t + 1]
        arrays = self.arrays
        y = np.concatenate([s[1:-1] for s in arrays])
        yb = np.repeat(np.arange(len(arrays), dtype=np.int64), self._lens - 2)
        return y, yb, np.concatenate([s[:-2] for s in arrays]), np.concatenate([s[2:] for s in arrays])

    @cached_property
    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Each candidate's route and position in its seq (-1: not in a route)."""
        y, yb = self.stops[0], self.stops[1]
        route_of = np.full(self.k, -1, dtype=np.int64)
        pos_of = np.full(self.k, -1, dtype=np.int64)
        route_of[y] = yb
        pos_of[y] = _positions(self._lens - 2, 1)
        return route_of, pos_of

    def where(self, q: int) -> tuple[int, int]:
        """(route, position in its seq) of viewpoint q."""
        route_of, pos_of = self.positions
        return int(route_of[q]), int(pos_of[q])

    @cached_property
    def flat(self) -> tuple[np.ndarray, np.ndarray]:
        """Every route's seq end to end, and where each begins (and the last ends)."""
        starts = np.zeros(len(self.arrays) + 1, dtype=np.int64)
        starts[1:] = np.cumsum(self._lens)
        return np.concatenate(self.arrays), starts


def _length(D: np.ndarray, seq: np.ndarray) -> float:
    """The length of a node sequence on ``D``."""
    return float(D[seq[:-1], seq[1:]].sum())


def _positions(counts: np.ndarray, first: int) -> np.ndarray:
    """``first, first + 1, ..`` for each run of ``counts``, end to end."""
    total = int(counts.sum())
    starts = np.cumsum(counts) - counts
    return np.arange(total, dtype=np.int64) - np.repeat(starts, counts) + first


class State:
    """Routes, their lengths, the chosen viewpoints and the per-target view count (mutable)."""

    def __init__(self, prob: ViewProblem, routes: list[list[int]]) -> None:
        self.prob = prob
        self.routes = [list(r) for r in routes]
        self.count = prob.fixed_count.astype(np.int32).copy()
        self.chosen = np.zeros(prob.k, dtype=bool)
        for r in self.routes:
            for q in r:
                self.chosen[q] = True
                self.count[prob.table.view(q)] += 1
        self.lengths = np.array([self.route_length(v) for v in range(prob.n_vehicles)], dtype=float)
        self._key: tuple[float, float] | None = None  # of the lengths, until a route changes
        self.dirty: set[int] = set(range(prob.n_vehicles))  # routes changed since the local search looked
        self.touched: set[int] = {q for r in self.routes for q in r}  # viewpoints whose neighbours changed
        self._cache: _Layout | None = None  # read off the routes, until a route changes
        self._arrays: list[np.ndarray | None] = [None] * prob.n_vehicles  # each route's seq, until it changes

    def copy(self) -> "State":
        other = State.__new__(State)
        other.prob = self.prob
        other.routes = [list(r) for r in self.routes]
        other.count = self.count.copy()
        other.chosen = self.chosen.copy()
        other.lengths = self.lengths.copy()
        other._key = self._key
        other.dirty = set(self.dirty)
        other.touched = set(self.touched)
        other._cache = self._cache  # derived from the same routes; never changed in place
        other._arrays = list(self._arrays)
        return other

    def seq(self, v: int) -> list[int]:
        return [self.prob.start(v)] + self.routes[v] + [self.prob.end(v)]

    def route_length(self, v: int) -> float:
        return _length(self.prob.D, np.array(self.seq(v), dtype=np.int64))

    def key(self) -> tuple[float, float]:
        if self._key is None:
            self._key = key_of(self.lengths, self.prob.alpha)
        return self._key

    def own(self, q: int) -> np.ndarray:
        """Targets only viewpoint q sees."""
        v = self.prob.table.view(q)
        return v[self.count[v] == 1]

    def _derived(self) -> "_Layout":
        if self._cache is None:
            arrays = self._arrays
            for v, a in enumerate(arrays):
                if a is None:
                    arrays[v] = np.array(self.seq(v), dtype=np.int64)
            self._cache = _Layout(list(arrays), self.prob.k)
        return self._cache

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every place a viewpoint can go: (previous node, next node, route, position of the next)."""
        return self._derived().edges

    def stops(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every viewpoint in a route: (node, route, previous node, next node)."""
        return self._derived().stops

    def where(self, q: int) -> tuple[int, int]:
        """(route, position in its seq) of viewpoint q."""
        return self._derived().where(q)

    def records(self) -> tuple[kernels.Routes, kernels.Views]:
        """The routes and the views as the compiled move costing reads them (:func:`mtusp.kernels.point_best`)."""
        lay, prob = self._derived(), self.prob
        routes = kernels.Routes(prob.D, self.lengths, float(self.lengths.sum()), float(prob.alpha), *lay.flat,
                                *lay.positions, *lay.edges, *lay.stops)
        table = prob.table
        return routes, kernels.Views(prob.near, self.chosen, table.dense, table.indptr, table.indices, self.count)

    # -- changes (each keeps lengths, chosen and count exact) --
    def set_route(self, v: int, route: list[int]) -> None:
        old = self.seq(v)
        before = dict(zip(old[1:-1], zip(old[:-2], old[2:])))
        self.routes[v] = route
        self._cache = None
        new = self.seq(v)
        touched = self.touched
        for q, p, n in zip(new[1:-1], new[:-2], new[2:]):
            if before.get(q) != (p, n):
                touched.add(q)
        arr = np.array(new, dtype=np.int64)
        self._arrays[v] = arr
        self.lengths[v] = _length(self.prob.D, arr)
        self._key = None
        self.dirty.add(v)

    def add(self, q: int) -> None:
        self.chosen[q] = True
        self.count[self.prob.table.view(q)] += 1

    def remove(self, q: int) -> None:
        self.chosen[q] = False
        self.count[self.prob.table.view(q)] -= 1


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
            j, a, i, kind, k, b, at, reverse, node, f, total = kernels.scan_points(*st.records(), *st.key(), qs,
                                                                                   t, end)
            if j < 0:
                t = end
                continue
            self._apply(st, int(qs[j]), int(a), int(i), int(kind), int(k), int(b), int(at), bool(reverse),
                        int(node), (float(f), float(total)))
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
                    if delta <= _EPS:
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
            if _better(key, st.key()):
                i, j = int(i), int(j)
                ra, rb = st.routes[a], st.routes[b]
                st.set_route(a, ra[:i] + rb[j:])
                st.set_route(b, rb[:j] + ra[i:])
                self._applied(st, "2-opt*", key)
                changed = True
        return changed

    def _apply(self, st: State, q: int, a: int, i: int, kind: int, k: int, b: int, at: int, reverse: bool,
               node: int, key: tuple[float, float]) -> None:
        """Apply the move :func:`mtusp.kernels.point_best` chose for q (stop i of route a)."""
        if kind == kernels.RELOCATE:
            self._relocate_action(st, a, i, k, b, at, reverse)()
            name = f"or-opt {k}"
        elif kind == kernels.EXCHANGE:
            self._exchange_action(st, q, node)()
            name = "exchange"
        elif kind == kernels.REPLACE:
            self._replace_action(st, a, i, node, a, i)()
            name = "replace"
        else:
            self._replace_action(st, a, i, node, b, at)()
            name = "replace elsewhere"
        self._applied(st, name, key)

    # -- actions (closures, so that the best move is applied after all are costed) --
    @staticmethod
    def _relocate_action(st: State, a: int, i: int, k: int, b: int, pos: int, reverse: bool):
        def act() -> None:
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
        return act

    @staticmethod
    def _exchange_action(st: State, x: int, y: int):
        def act() -> None:
            for v, r in enumerate(st.routes):
                if x in r or y in r:
                    st.set_route(v, [y if t == x else x if t == y else t for t in r])
        return act

    @staticmethod
    def _replace_action(st: State, a: int, i: int, q_new: int, b: int, pos: int):
        def act() -> None:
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
        return act


def repair(st: State, rng: np.random.Generator, *, noise: float = 0.0, stop: Callable[[], bool] | None = None) -> None:
    """Insert viewpoints until every target is seen: least (detour + stop cost) per new cell, makespan penalised."""
    prob, D, table = st.prob, st.prob.D, st.prob.table
    unseen = np.flatnonzero(st.count == 0)
    left = len(unseen)
    if not left:
        return
    gain = np.zeros(prob.k, dtype=np.int64)  # unseen targets each candidate sees
    repairkernels.count_viewers(table.viewers_indptr, table.viewers, unseen, gain, 1)
    while True:
        cand = np.flatnonzero((gain > 0) & ~st.chosen)
        if not len(cand):
            if (st.count == 0).any():
                raise RuntimeError("a target no candidate sees (the view table should prevent this)")
            return
        prev, nxt, route, pos = st.edges()
        rand = rng.random((len(cand), len(prev))) if noise > 0 else _NO_RAND
        ci, ei = repairkernels.insert_best(D, cand, prev, nxt, route, st.lengths, gain, float(prob.alpha),
                                     float(prob.stop_cost_m), float(noise), rand)
        q, b, p = int(cand[ci]), int(route[ei]), int(pos[ei])
        newly = prob.table.view(q)
        newly = newly[st.count[newly] == 0]
        st.add(q)
        rb = st.routes[b]
        st.set_route(b, rb[:p - 1] + [q] + rb[p - 1:])
        repairkernels.count_viewers(table.viewers_indptr, table.viewers, newly, gain, -1)
        left -= len(newly)
        if not left:
            return


def _destroy(st: State, rng: np.random.Generator, config: SearchConfig, share: tuple[float, float] | None = None
             ) -> None:
    """Remove the viewpoints nearest a random viewpoint of the longest route (any route when alpha < 0.5):
    ``config.destroy`` of them, or with ``share`` that share of all (a kick)."""
    prob = st.prob
    points = [q for r in st.routes for q in r]
    if not points:
        return
    if prob.alpha >= 0.5 and rng.random() < 0.8:
        pool = st.routes[int(np.argmax(st.lengths))] or points
    else:
        pool = points
    seed = int(pool[int(rng.integers(len(pool)))])
    if share is None:
        k = int(rng.integers(config.destroy[0], config.destroy[1] + 1))
    else:
        k = max(config.destroy[1], int(round(rng.uniform(*share) * len(points))))
    pts = np.array(points)
    near = pts[np.argsort(prob.D[seed, pts], kind="stable")[:k]]
    gone = set(int(x) for x in near)
    for q in gone:
        st.remove(q)
    for v in range(prob.n_vehicles):
        if any(q in gone for q in st.routes[v]):
            st.set_route(v, [q for q in st.routes[v] if q not in gone])


def first_routes(prob: ViewProblem, rng: np.random.Generator, warm: list[list[int]] | None = None) -> State:
    """The first plan: the warm routes (if any), then a repair from there (from empty routes: a detour-weighted cover)."""
    st = State(prob, warm or [[] for _ in range(prob.n_vehicles)])
    repair(st, rng)
    return st


def search(prob: ViewProblem, st: State, *, rng: np.random.Generator, stop: StoppingCriterion,
           config: SearchConfig = SearchConfig(), on_best: Callable[[int, float], None] | None = None,
           hard_stop: Callable[[], bool] = lambda: False, local: LocalSearch | None = None) -> ViewResult:
    """Local search from ``st``, then large-neighbourhood steps until ``stop(iteration)``; the best routes.

    ``local``: the local search to use (default: a new one on ``prob`` and ``rng``)."""
    ls = local or LocalSearch(prob, rng)
    ls.run(st, hard_stop)
    best, best_key = st.copy(), st.key()
    cur = st
    it = improvements = since = restarts = 0
    while not stop(it) and any(cur.routes):
        it += 1
        trial = cur.copy()
        _destroy(trial, rng, config)
        repair(trial, rng, noise=0.3)
        ls.run(trial, hard_stop, rounds=config.rounds)
        key = trial.key()
        if _better(key, best_key):
            best, best_key = trial.copy(), key
            improvements += 1
            since = 0
            if on_best is not None:
                on_best(it, key[0])
        else:
            since += 1
        if _better(key, cur.key()) or key[0] <= cur.key()[0] * (1 + config.accept_worse):
            cur = trial
        if since >= config.restart_after:
            cur, since = best.copy(), 0
            restarts += 1
            if config.kick_every and restarts % config.kick_every == 0:  # leave the best's basin
                _destroy(cur, rng, config, share=config.kick_share)
                repair(cur, rng, noise=0.3)
                ls.run(cur, hard_stop, rounds=config.rounds)
    lengths = tuple(float(x) for x in best.lengths)
    return ViewResult(tuple(tuple(int(q) for q in r) for r in best.routes), lengths, best_key[0], it,
                      improvements, ls.moves)
