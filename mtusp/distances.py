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
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from mtusp.cover import Cover
from mtusp.grid import GridGraph, build_graph
from mtusp.jit import kernel, warmer

log = logging.getLogger(__name__)

MAX_POINTS_PER_SET = 8
THREADS = min(2, os.cpu_count() or 1)  # threads of a many-source search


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


@kernel
def _push(heap_d, heap_v, size, d, v):
    """Push (d, v) on the binary min-heap (by d) held in the first ``size`` slots; the new size."""
    i = size
    while i > 0:
        up = (i - 1) // 2
        if heap_d[up] <= d:
            break
        heap_d[i], heap_v[i] = heap_d[up], heap_v[up]
        i = up
    heap_d[i], heap_v[i] = d, v
    return size + 1


@kernel
def _pop(heap_d, heap_v, size):
    """Remove the heap's least entry, which the caller read from slot 0; the new size."""
    size -= 1
    d, v = heap_d[size], heap_v[size]
    i = 0
    while True:
        kid = 2 * i + 1
        if kid >= size:
            break
        if kid + 1 < size and heap_d[kid + 1] < heap_d[kid]:
            kid += 1
        if d <= heap_d[kid]:
            break
        heap_d[i], heap_v[i] = heap_d[kid], heap_v[kid]
        i = kid
    heap_d[i], heap_v[i] = d, v
    return size


@kernel(nogil=True)
def _dijkstra_rows(indptr, indices, data, sources, columns, limit, out):
    """``out[s, j]``: the shortest-path length from node ``sources[s]`` to node ``columns[j]``
    (inf beyond ``limit``, as scipy's ``dijkstra(..., limit=limit)``). Only the nodes a search
    reaches are reset between sources, so a bounded search costs its neighbourhood, not the graph."""
    n = len(indptr) - 1
    dist = np.full(n, np.inf)
    seen = np.empty(n, dtype=np.int64)
    heap_d = np.empty(len(data) + 1)  # each edge pushes at most once
    heap_v = np.empty(len(data) + 1, dtype=np.int64)
    for s in range(len(sources)):
        src = sources[s]
        dist[src] = 0.0
        seen[0] = src
        n_seen = 1
        size = _push(heap_d, heap_v, 0, 0.0, src)
        while size > 0:
            d, u = heap_d[0], heap_v[0]
            size = _pop(heap_d, heap_v, size)
            if d > dist[u]:  # an outdated entry: u was reached shorter since
                continue
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                nd = d + data[e]
                if nd < dist[v] and nd <= limit:
                    if dist[v] == np.inf:
                        seen[n_seen] = v
                        n_seen += 1
                    dist[v] = nd
                    size = _push(heap_d, heap_v, size, nd, v)
        for j in range(len(columns)):
            out[s, j] = dist[columns[j]]
        for i in range(n_seen):
            dist[seen[i]] = np.inf


@kernel
def _astar(indptr, indices, data, rows, cols, a, b, limit, step):
    """Nodes of a shortest path from ``a`` to ``b`` (inclusive; empty when none is at most ``limit``
    long): A* with the octile distance on cells ``step`` metres apart, which never overestimates
    an 8-connected grid path."""
    n = len(indptr) - 1
    g = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    heap_d = np.empty(len(data) + 1)
    heap_v = np.empty(len(data) + 1, dtype=np.int64)
    diag = np.sqrt(2.0) - 1.0
    g[a] = 0.0
    size = _push(heap_d, heap_v, 0, 0.0, a)
    while size > 0:
        u = heap_v[0]
        size = _pop(heap_d, heap_v, size)
        if done[u]:
            continue
        if u == b:
            break
        done[u] = True
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            nd = g[u] + data[e]
            if nd < g[v]:
                dr, dc = abs(rows[v] - rows[b]), abs(cols[v] - cols[b])
                f = nd + step * (max(dr, dc) + diag * min(dr, dc))
                if f <= limit:
                    g[v] = nd
                    pred[v] = u
                    size = _push(heap_d, heap_v, size, f, v)
    if not np.isfinite(g[b]):
        return np.zeros(0, dtype=np.int64)
    k = 1
    v = b
    while v != a:
        v = pred[v]
        k += 1
    path = np.empty(k, dtype=np.int64)
    v = b
    for i in range(k - 1, -1, -1):
        path[i] = v
        v = pred[v]
    return path


def _rows(graph: GridGraph, sources: np.ndarray, columns: np.ndarray, limit: float, dtype=np.float32) -> np.ndarray:
    """Shortest-path lengths (metres, float32 or float64) from each of the ``sources`` nodes to each
    of the ``columns`` nodes: exact up to ``limit``, inf beyond."""
    sources = np.asarray(sources, dtype=np.int64)
    columns = np.asarray(columns, dtype=np.int64)
    out = np.empty((len(sources), len(columns)), dtype=dtype)
    indptr, indices, data = graph.arrays[:3]
    workers = min(THREADS, len(sources) // 8)  # a thread pays off for a few sources at least
    if workers < 2:
        _dijkstra_rows(indptr, indices, data, sources, columns, float(limit), out)
        return out
    cuts = np.linspace(0, len(sources), workers + 1).astype(int)
    with ThreadPoolExecutor(max_workers=workers) as pool:  # the compiled search releases the GIL
        jobs = [pool.submit(_dijkstra_rows, indptr, indices, data, sources[lo:hi], columns, float(limit), out[lo:hi])
                for lo, hi in zip(cuts[:-1], cuts[1:])]
        for job in jobs:
            job.result()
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
            self.hub_dist = _rows(graph, self.nodes[hub_nodes], self.nodes, np.inf).T.copy()

    def _compute(self, sources: np.ndarray, limit: float, workers: int) -> np.ndarray:
        graph, cols = self.graph, self.nodes
        src = self.nodes[sources]
        # a second process pays off only for seconds of work (forking and pickling cost ~0.3 s)
        if workers > 1 and len(src) * len(cols) > 2e7:
            chunks = np.array_split(src, workers * 4)
            with ProcessPoolExecutor(max_workers=workers) as pool:
                parts = list(pool.map(_rows, [graph] * len(chunks), chunks, [cols] * len(chunks),
                                      [limit] * len(chunks)))
            return np.concatenate(parts)
        return _rows(graph, src, cols, limit)

    def _fill_full(self, rows: np.ndarray) -> None:
        rows = rows[~self.full[rows]]
        if not len(rows):
            return
        d = _rows(self.graph, self.nodes[rows], self.nodes, np.inf)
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
    args = (*graph.arrays, int(a), int(b))
    limit = length_hint_m * 1.0001 + 1e-6 if np.isfinite(length_hint_m) else np.inf
    path = _astar(*args, limit, graph.step)
    if not len(path) and np.isfinite(limit):
        path = _astar(*args, np.inf, graph.step)
    if not len(path):
        raise ValueError("no grid path between two route points (they are in different components)")
    return graph.cells[path]


@warmer
def _warm() -> None:
    """Compile (or load) the shortest-path searches with the argument types the planner passes."""
    graph = build_graph(np.ones((2, 2), dtype=bool), 1.0)
    for dtype in (np.float32, np.float64):
        _rows(graph, np.array([0]), np.array([1, 2]), 2.0, dtype)
    grid_path(graph, 0, 3, 1.5)
