"""Candidate points of the cover's sets and shortest-path distances between them.

Each rectangle contributes its centre and corner cells as candidate points;
a candidate also belongs to every other rectangle that contains it (up to a
cap), so overlapping sets share points and the route graph sees the zero-cost
transitions of the paper's Figure 7.

Distances are shortest paths on the grid graph G(A). No dense all-pairs
matrix over all cells is built: Dijkstra runs from the candidate points
only, bounded to a neighbourhood (the distances a good route uses: exact).
A longer distance, the first time it is asked for, is estimated from above
through hub points (full Dijkstra rows from a few dozen well-spread
candidates): d(p, q) <= min_h d(p, h) + d(h, q). The depots' rows are exact.
"""

from __future__ import annotations

import logging
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from mtusp.cover import Cover
from mtusp.grid import GridGraph

log = logging.getLogger(__name__)

MAX_POINTS_PER_SET = 8


@dataclass(frozen=True)
class Candidates:
    """Route-graph nodes: ``cells[k] = (r, c)``; ``set_nodes[j]`` are the nodes inside set j."""

    cells: np.ndarray
    set_nodes: tuple[np.ndarray, ...]
    n_set_points: int  # nodes 0..n_set_points-1 come from the sets; the rest are depots


def candidates(cover: Cover, depots: list[tuple[int, int]]) -> Candidates:
    """Centre and corners of each rectangle, shared among the rectangles holding them, then the depots."""
    index: dict[tuple[int, int], int] = {}
    own: list[list[int]] = []
    for q in cover.rects:
        pts = [((q.r0 + q.r1) // 2, (q.c0 + q.c1) // 2), (q.r0, q.c0), (q.r0, q.c1), (q.r1, q.c0), (q.r1, q.c1)]
        ids = []
        for p in pts:
            k = index.setdefault(p, len(index))
            if k not in ids:
                ids.append(k)
        own.append(ids)
    n_set = len(index)
    cells = np.array(list(index.keys()), dtype=np.int64).reshape(-1, 2)
    set_nodes = []
    for q, ids in zip(cover.rects, own):
        inside = np.flatnonzero(q.contains(cells[:, 0], cells[:, 1]))
        foreign = [int(k) for k in inside if k not in ids]
        if len(ids) + len(foreign) > MAX_POINTS_PER_SET:
            cr, cc = (q.r0 + q.r1) / 2, (q.c0 + q.c1) / 2
            foreign.sort(key=lambda k: (cells[k, 0] - cr) ** 2 + (cells[k, 1] - cc) ** 2)
            foreign = foreign[: MAX_POINTS_PER_SET - len(ids)]
        set_nodes.append(np.array(ids + foreign, dtype=np.int64))
    depot_cells = np.array(depots, dtype=np.int64).reshape(-1, 2)
    return Candidates(np.concatenate([cells, depot_cells]), tuple(set_nodes), n_set)


def _rows(csr, sources: np.ndarray, columns: np.ndarray, limit: float) -> np.ndarray:
    out = np.empty((len(sources), len(columns)), dtype=np.float32)
    for lo in range(0, len(sources), 128):
        d = dijkstra(csr, directed=True, indices=sources[lo:lo + 128], limit=limit)
        out[lo:lo + 128] = d[:, columns]
    return out


class DistanceOracle:
    """Shortest-path distances (metres) between candidate nodes, filled as they are needed."""

    def __init__(self, graph: GridGraph, cand: Candidates, local_limit_m: float, *, workers: int | None = None,
                 full_rows: np.ndarray | None = None, hubs: int = 64) -> None:
        """Exact distances up to ``local_limit_m`` from every candidate (everywhere from the ``full_rows`` ones)."""
        self.graph = graph
        self.nodes = graph.index[cand.cells[:, 0], cand.cells[:, 1]]
        if (self.nodes < 0).any():
            raise ValueError("a candidate point lies outside the free space")
        n = len(self.nodes)
        self.full = np.zeros(n, dtype=bool)
        self.full_rows_computed = 0
        workers = workers or min(2, os.cpu_count() or 1)
        sources = np.arange(n)
        wanted_full = np.zeros(n, dtype=bool) if full_rows is None else full_rows
        self.D = np.full((n, n), np.inf, dtype=np.float32)
        local = sources[~wanted_full]
        if len(local):
            self.D[local] = self._compute(local, local_limit_m, workers)
        if wanted_full.any():
            self._fill_full(np.flatnonzero(wanted_full))
        # a bounded search from p may reach q while the one from q stopped short: keep the known value
        self.D = np.minimum(self.D, self.D.T)
        np.fill_diagonal(self.D, 0.0)
        # exact everywhere when the bounded searches were not bounded at all
        self.complete = bool(np.isinf(local_limit_m) or self.full.all())
        self.estimated = 0
        if self.complete:
            self.full[:] = True
            self.hub_dist = np.zeros((n, 0), dtype=np.float32)
        else:
            hub_nodes = _spread(cand.cells, hubs)
            self.hub_dist = _rows(graph.csr, self.nodes[hub_nodes], self.nodes, np.inf).T.copy()

    def _compute(self, sources: np.ndarray, limit: float, workers: int) -> np.ndarray:
        csr, cols = self.graph.csr, self.nodes
        src = self.nodes[sources]
        # a second process pays off only for seconds of work (forking and pickling cost ~0.3 s)
        if workers > 1 and len(src) * len(cols) > 2e7:
            chunks = np.array_split(src, workers * 4)
            with ProcessPoolExecutor(max_workers=workers) as pool:
                parts = list(pool.map(_rows, [csr] * len(chunks), chunks, [cols] * len(chunks),
                                      [limit] * len(chunks)))
            return np.concatenate(parts)
        return _rows(csr, src, cols, limit)

    def _fill_full(self, rows: np.ndarray) -> None:
        rows = rows[~self.full[rows]]
        if not len(rows):
            return
        d = _rows(self.graph.csr, self.nodes[rows], self.nodes, np.inf)
        self.D[rows] = d
        self.D[:, rows] = d.T
        self.full[rows] = True
        self.full_rows_computed += len(rows)

    def block(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Distances from nodes ``p`` to nodes ``q`` (a len(p) x len(q) array)."""
        b = self.D[p[:, None], q]
        if not self.complete and b.max() == np.inf:
            est = (self.hub_dist[p][:, None, :] + self.hub_dist[q][None, :, :]).min(axis=2)
            b = np.where(np.isinf(b), est, b)
            self.D[p[:, None], q] = b
            self.D[q[:, None], p] = b.T
            self.estimated += int(b.size)
        return b

    def set_distances(self, set_nodes: tuple[np.ndarray, ...]) -> np.ndarray:
        """The M x M matrix of the least node-to-node distance between sets (inf where unknown yet)."""
        m = len(set_nodes)
        flat = np.concatenate(set_nodes)
        starts = np.cumsum([0] + [len(s) for s in set_nodes])[:-1]
        rowmin = np.minimum.reduceat(self.D[flat], starts, axis=0)
        return np.minimum.reduceat(rowmin[:, flat], starts, axis=1).reshape(m, m)


def _spread(cells: np.ndarray, k: int) -> np.ndarray:
    """k well-spread rows of ``cells`` by farthest-point sampling (deterministic)."""
    k = min(k, len(cells))
    pts = cells.astype(float)
    chosen = [0]
    dist = np.hypot(*(pts - pts[0]).T)
    for _ in range(1, k):
        nxt = int(dist.argmax())
        chosen.append(nxt)
        dist = np.minimum(dist, np.hypot(*(pts - pts[nxt]).T))
    return np.array(chosen, dtype=np.int64)


def grid_path(graph: GridGraph, a: int, b: int, length_hint_m: float) -> np.ndarray:
    """Cells (r, c) of a shortest grid path between graph nodes a and b (inclusive), ``length_hint_m`` long."""
    if a == b:
        return graph.cells[[a]]
    limit = length_hint_m * 1.0001 + 1e-6 if np.isfinite(length_hint_m) else np.inf
    _, pred = dijkstra(graph.csr, directed=True, indices=a, limit=limit, return_predecessors=True)
    if pred[b] < 0:
        _, pred = dijkstra(graph.csr, directed=True, indices=a, return_predecessors=True)
        if pred[b] < 0:
            raise ValueError("no grid path between two route points (they are in different components)")
    chain = [b]
    while chain[-1] != a:
        chain.append(int(pred[chain[-1]]))
    return graph.cells[chain[::-1]]
