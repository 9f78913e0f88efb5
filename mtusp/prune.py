"""Dropping surveillance points whose view others already give (beyond the paper).

Visiting one point of every set guarantees coverage, but a point usually
sees much more than its own rectangle, so many stops are redundant. A stop
may go when every target cell it sees is also seen by another kept stop or a
start; stops that save the longest detour go first. What remains is a set of
fixed points that together see every target cell, whatever order they are
driven in, so the search can then reorder them freely.
"""

from __future__ import annotations

import logging

import numpy as np

from mtusp.area import Area
from mtusp.distances import DistanceOracle
from mtusp.visibility import visible_from

log = logging.getLogger(__name__)


class ViewCache:
    """Flat indices of the target cells each candidate node sees, computed once per node."""

    def __init__(self, area: Area, cells: np.ndarray, targets: np.ndarray, sensor_range_m: float) -> None:
        self.area, self.cells, self.targets, self.sensor_range_m = area, cells, targets, sensor_range_m
        self._views: dict[int, np.ndarray] = {}

    def view(self, node: int) -> np.ndarray:
        got = self._views.get(node)
        if got is None:
            r, c = self.cells[node]
            x, y = self.area.cell_center(r, c)
            mask = visible_from(self.area, (float(x), float(y)), self.sensor_range_m, self.targets)
            got = self._views[node] = np.flatnonzero(mask.ravel())
        return got

    def point_view(self, xy: tuple[float, float]) -> np.ndarray:
        mask = visible_from(self.area, xy, self.sensor_range_m, self.targets)
        return np.flatnonzero(mask.ravel())


def prune_stops(routes: list[list[int]], starts: list[int], fixed_views: list[np.ndarray], views: ViewCache,
                oracle: DistanceOracle, finishes: list[int] | None) -> list[list[int]]:
    """Routes of nodes with the redundant stops removed (order kept)."""
    size = views.targets.size
    count = np.zeros(size, dtype=np.int32)
    for fv in fixed_views:
        count[fv] += 1
    uniq: dict[int, int] = {}
    for route in routes:
        for node in route:
            uniq[node] = uniq.get(node, 0) + 1
    for node in uniq:
        count[views.view(node)] += 1
    def d(a: int, b: int) -> float:  # through block(): far pairs not asked for yet are estimated, never inf
        return float(oracle.block(np.array([a]), np.array([b]))[0, 0])

    savings = []
    for vi, route in enumerate(routes):
        path = [starts[vi]] + route + ([finishes[vi]] if finishes is not None else [])
        for k, node in enumerate(route):
            prev = path[k]
            nxt = path[k + 2] if k + 2 < len(path) else None
            save = d(prev, node) + (d(node, nxt) - d(prev, nxt) if nxt is not None else 0.0)
            savings.append((-float(save), vi, k, node))
    savings.sort()
    drop: set[tuple[int, int]] = set()
    remaining = dict(uniq)
    for _, vi, k, node in savings:
        if remaining[node] > 1:  # the same point stands in the route twice: drop the copy
            remaining[node] -= 1
            drop.add((vi, k))
            continue
        vis = views.view(node)
        if len(vis) == 0 or count[vis].min() >= 2:
            count[vis] -= 1
            remaining[node] -= 1
            drop.add((vi, k))
    out = [[node for k, node in enumerate(route) if (vi, k) not in drop] for vi, route in enumerate(routes)]
    log.debug("pruned %d of %d stops", len(drop), sum(len(r) for r in routes))
    return out
