"""The viewpoint search's problem and state (the default method): routes of candidate viewpoints,
their lengths, the chosen viewpoints and the per-target view count, kept exact under every change.

A per-target count of how many chosen viewpoints (and starts) see each cell says which cells a
viewpoint alone sees (its *own* cells). Distances are the dense matrix ``D`` over candidates, depots
and a free-end node (distance 0 to and from everything). :meth:`State.records` gives the routes and
views as the compiled move costing reads them (:mod:`mtusp.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mtusp import kernels
from mtusp.objective import weigh
from mtusp.viewpoints import ViewTable

EPS = 1e-9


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


def key_of(lengths, alpha: float) -> tuple[float, float]:
    """The comparison key (F, total) of routes of ``lengths`` (an array, summed as numpy sums)."""
    total = float(np.sum(lengths))
    worst = float(np.max(lengths)) if len(lengths) else 0.0
    return weigh(worst, total, alpha), total


def better(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] < b[0] - EPS or (a[0] <= b[0] + EPS and a[1] < b[1] - EPS)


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
        self._records: tuple[kernels.Routes, kernels.Views] | None = None  # the kernels' view of both, likewise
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
        other._records = None  # holds this state's own arrays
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
        """The routes and the views as the compiled move costing reads them (:func:`mtusp.kernels.point_best`),
        built once per change of the routes (``chosen`` and ``count`` change in place)."""
        if self._records is None:
            lay, prob, table = self._derived(), self.prob, self.prob.table
            routes = kernels.Routes(prob.D, self.lengths, float(self.lengths.sum()), float(prob.alpha), *lay.flat,
                                    *lay.positions, *lay.edges, *lay.stops)
            views = kernels.Views(prob.near, self.chosen, table.dense, table.indptr, table.indices, self.count)
            self._records = routes, views
        return self._records

    # -- changes (each keeps lengths, chosen and count exact) --
    def set_route(self, v: int, route: list[int]) -> None:
        old = self.seq(v)
        before = dict(zip(old[1:-1], zip(old[:-2], old[2:])))
        self.routes[v] = route
        self._cache = self._records = None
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
