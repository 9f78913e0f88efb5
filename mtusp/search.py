"""What the searches share: the objective (eq. 1), solutions, construction, warm starts.

F = alpha * max_i f_i + (1 - alpha) * sum_i f_i. Solutions compare by the key
(F, sum): with alpha = 1 a move that shortens a route other than the longest
one is still preferred, which the plain objective cannot see.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mtusp.routes import RouteGraph, RouteState

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SearchResult:
    """The best assignment found: one tuple of set ids per vehicle, in visiting order."""

    routes: tuple[tuple[int, ...], ...]
    costs: tuple[float, ...]
    objective: float
    iterations: int
    evaluations: int
    improvements: int


def objective(costs, alpha: float) -> tuple[float, float]:
    total = float(sum(costs))
    worst = float(max(costs)) if len(costs) else 0.0
    if alpha == 1.0:  # not alpha * worst + 0 * total: 0 * inf is nan
        return worst, total
    if alpha == 0.0:
        return total, total
    return alpha * worst + (1 - alpha) * total, total


def nearest_sets(set_dist: np.ndarray, k: int) -> np.ndarray:
    """For each set, its k nearest other sets (by least node distance)."""
    m = set_dist.shape[0]
    k = max(0, min(k, m - 1))
    if k == 0:
        return np.zeros((m, 0), dtype=np.int64)
    d = set_dist.copy()
    np.fill_diagonal(d, np.inf)
    near = np.argpartition(d, k - 1, axis=1)[:, :k]
    order = np.take_along_axis(d, near, axis=1).argsort(axis=1)
    return np.take_along_axis(near, order, axis=1)


def construct(rg: RouteGraph, n_vehicles: int, alpha: float, near: np.ndarray, order: list[int],
              routes: list[list[int]] | None = None, close: np.ndarray | None = None) -> list[RouteState]:
    """Greedy insertion: each set in ``order`` goes where the objective key grows least.

    Positions tried: next to the set's nearest already-placed sets, and the
    first and last position of every route. ``routes`` seeds the routes
    (a warm start). ``close[x, y]`` says whether the distance between two sets
    is known cheaply; route ends far from the set are not tried (unless
    nothing else is), which would cost a full shortest-path search each.
    """
    states = [rg.build(v, list(routes[v]) if routes else []) for v in range(n_vehicles)]
    where: dict[int, int] = {}
    for v, st in enumerate(states):
        for x in st.seq:
            where[x] = v
    for x in order:
        if x in where:
            continue
        costs = [st.cost for st in states]
        best = None
        options: set[tuple[int, int]] = set()
        for v, st in enumerate(states):
            if not st.seq or close is None or close[x, st.seq[0]]:
                options.add((v, 1))
            if st.seq and (close is None or close[x, st.seq[-1]]):
                options.add((v, len(st.seq) + 1))
        for y in near[x]:
            v = where.get(int(y))
            if v is not None:
                j = states[v].seq.index(int(y)) + 1
                options.add((v, j))
                options.add((v, j + 1))
        if not options:
            for v, st in enumerate(states):
                options.update({(v, 1), (v, len(st.seq) + 1)})
        for v, pos in options:
            c = rg.splice(states[v], pos, pos, [x])
            trial = costs.copy()
            trial[v] = c
            key = objective(trial, alpha)
            if best is None or key < best[0]:
                best = (key, v, pos)
        _, v, pos = best
        seq = states[v].seq
        states[v] = rg.build(v, seq[: pos - 1] + [x] + seq[pos - 1:])
        where[x] = v
    return states


def order_by_distance(start_dist: np.ndarray) -> list[int]:
    """Sets by their distance from the nearest start, nearest first."""
    return [int(i) for i in np.argsort(start_dist, kind="stable")]
