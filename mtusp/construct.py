"""The first plan: greedy insertion of sets where the objective grows least (beyond the paper).

Sets are taken nearest the starts first; each is inserted next to one of its
nearest placed sets or at a route's end, each position costed exactly by
splicing the route graph's DP vectors.
"""

from __future__ import annotations

import numpy as np

from mtusp.objective import objective
from mtusp.routes import RouteGraph, RouteState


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


def construct(rg: RouteGraph, n_vehicles: int, *, alpha: float, near: np.ndarray, order: list[int],
              routes: list[list[int]] | None = None, close: np.ndarray | None = None) -> list[RouteState]:
    """Greedy insertion: each set in ``order`` goes where the objective key grows least.

    Positions tried: next to the set's nearest already-placed sets, and the
    first and last position of every route. ``routes`` seeds the routes
    (a warm start). ``close[x, y]`` says whether the distance between two sets
    is known cheaply; route ends far from the set are not tried (unless
    nothing else is), which would cost a full shortest-path search each.
    """
    states = [rg.build(vi, list(routes[vi]) if routes else []) for vi in range(n_vehicles)]
    where: dict[int, int] = {}
    for vi, st in enumerate(states):
        for x in st.seq:
            where[x] = vi
    for x in order:
        if x in where:
            continue
        costs = [st.cost for st in states]
        best = None
        options: set[tuple[int, int]] = set()
        for vi, st in enumerate(states):
            if not st.seq or close is None or close[x, st.seq[0]]:
                options.add((vi, 1))
            if st.seq and (close is None or close[x, st.seq[-1]]):
                options.add((vi, len(st.seq) + 1))
        for y in near[x]:
            vi = where.get(int(y))
            if vi is not None:
                j = states[vi].seq.index(int(y)) + 1
                options.add((vi, j))
                options.add((vi, j + 1))
        if not options:
            for vi, st in enumerate(states):
                options.update({(vi, 1), (vi, len(st.seq) + 1)})
        for vi, pos in options:
            c = rg.splice(states[vi], pos, pos, [x])
            trial = costs.copy()
            trial[vi] = c
            key = objective(trial, alpha)
            if best is None or key < best[0]:
                best = (key, vi, pos)
        _, vi, pos = best
        seq = states[vi].seq
        states[vi] = rg.build(vi, seq[: pos - 1] + [x] + seq[pos - 1:])
        where[x] = vi
    return states


def order_by_distance(start_dist: np.ndarray) -> list[int]:
    """Sets by their distance from the nearest start, nearest first."""
    return [int(i) for i in np.argsort(start_dist, kind="stable")]
