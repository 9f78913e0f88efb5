"""The grid graph G(A): free cells, 8-connected moves, reachability, the variable-sized grid.

Moves go to the 8 neighbours; a diagonal move needs both orthogonal
neighbours free, so a path never squeezes between two diagonal obstacle
cells (the same rule the visibility check uses). Edge weights are metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from mtusp.area import Area
from mtusp.jit import kernel, warmer

_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


@dataclass(frozen=True)
class GridGraph:
    """Free cells as graph nodes: ``index[r, c]`` is the node id or -1; ``cells[k] = (r, c)``; the edges
    as compressed rows (node k's neighbours ``indices[indptr[k]:indptr[k + 1]]``, ascending, at
    ``weights`` metres)."""

    index: np.ndarray
    cells: np.ndarray
    indptr: np.ndarray  # int64, n + 1
    indices: np.ndarray  # int64
    weights: np.ndarray  # float64

    @property
    def n(self) -> int:
        return len(self.cells)

    @cached_property
    def csr(self):
        """The edges as a scipy CSR matrix (for tools and tests; scipy is imported only here)."""
        import scipy.sparse as sp

        return sp.csr_matrix((self.weights, self.indices, self.indptr), shape=(self.n, self.n))

    @cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the compiled searches of :mod:`mtusp.distances` read: the CSR arrays and each node's
        row and column."""
        return (self.indptr, self.indices, self.weights, np.ascontiguousarray(self.cells[:, 0], dtype=np.int64),
                np.ascontiguousarray(self.cells[:, 1], dtype=np.int64))

    @cached_property
    def step(self) -> float:
        """Metres of an orthogonal move (the cell size; 1.0 for a graph without edges)."""
        return float(self.weights.min()) if len(self.weights) else 1.0


def build_graph(free: np.ndarray, resolution_m: float) -> GridGraph:
    """The undirected 8-connected movement graph over ``free`` cells, without corner cutting.

    Every edge is stored in both directions with one weight (the matrix is symmetric), so
    a search follows the rows as they are (:mod:`mtusp.distances`)."""
    h, w = free.shape
    index = np.full((h, w), -1, dtype=np.int64)
    rr, cc = np.nonzero(free)
    index[rr, cc] = np.arange(len(rr))
    src, dst, wts = [], [], []
    for dr, dc, length in _MOVES:
        r2, c2 = rr + dr, cc + dc
        ok = (r2 >= 0) & (r2 < h) & (c2 >= 0) & (c2 < w)
        a_r, a_c, b_r, b_c = rr[ok], cc[ok], r2[ok], c2[ok]
        ok = free[b_r, b_c]
        if dr and dc:
            ok &= free[a_r + dr, a_c] & free[a_r, a_c + dc]
        src.append(index[a_r[ok], a_c[ok]])
        dst.append(index[b_r[ok], b_c[ok]])
        wts.append(np.full(int(ok.sum()), length * resolution_m))
    n = len(rr)
    s, d, wt = np.concatenate(src), np.concatenate(dst), np.concatenate(wts)
    rows, cols, both = np.concatenate([s, d]), np.concatenate([d, s]), np.concatenate([wt, wt])
    order = np.lexsort((cols, rows))  # by row, then column: the canonical CSR order
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return GridGraph(index, np.stack([rr, cc], axis=1), indptr, cols[order].astype(np.int64),
                     both[order].astype(np.float64))


@kernel
def _label4(free, labels):
    """Number the 4-connected components of ``free`` into ``labels`` (0 blocked), in the order a row-major
    scan meets their first cells (as ``scipy.ndimage.label`` numbers them); their count."""
    h, w = free.shape
    stack = np.empty(h * w, dtype=np.int64)
    count = 0
    for r0 in range(h):
        for c0 in range(w):
            if not free[r0, c0] or labels[r0, c0]:
                continue
            count += 1
            labels[r0, c0] = count
            stack[0] = r0 * w + c0
            top = 1
            while top > 0:
                top -= 1
                r, c = stack[top] // w, stack[top] % w
                for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                    r2, c2 = r + dr, c + dc
                    if 0 <= r2 < h and 0 <= c2 < w and free[r2, c2] and not labels[r2, c2]:
                        labels[r2, c2] = count
                        stack[top] = r2 * w + c2
                        top += 1
    return count


def components(free: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components of free cells under the movement rule: labels (0 = blocked) and their count.

    With no corner cutting, a diagonal move needs both orthogonal neighbours free, so 8-connected
    moves connect exactly the 4-connected cells."""
    free = np.ascontiguousarray(free, dtype=bool)
    labels = np.zeros(free.shape, dtype=np.int32)
    count = _label4(free, labels)
    return labels, int(count)


def reachable_mask(area: Area, start_cells: Sequence[tuple[int, int]]) -> np.ndarray:
    """Free cells in the same component as at least one start cell (row, column); blocked starts reach nothing."""
    labels, _ = components(area.free)
    keep = {int(labels[r, c]) for r, c in start_cells}
    keep.discard(0)
    return np.isin(labels, sorted(keep)) if keep else np.zeros_like(area.free)


def reachable_from_points(area: Area, starts_xy: Sequence[Sequence[float]]) -> np.ndarray:
    """Free cells reachable from the map-frame points ``starts_xy`` (metres); raises if a point is off the map."""
    return reachable_mask(area, [area.cell_of(float(x), float(y)) for x, y in starts_xy])


def largest_component(free: np.ndarray) -> np.ndarray:
    """The free cells of the largest component (all False when nothing is free)."""
    labels, count = components(free)
    if count == 0:
        return np.zeros_like(free, dtype=bool)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    return labels == (int(np.argmax(sizes)) + 1)


@dataclass(frozen=True)
class VariableGrid:
    """The paper's variable-sized grid: runs of identical rows and columns merged into blocks.

    ``row_start[r]`` / ``row_end[r]`` are the first / last row of the block that
    holds row r (likewise for columns); ``row_breaks`` / ``col_breaks`` are the
    block boundaries, so the grid has ``len(row_breaks) - 1`` x ``len(col_breaks) - 1``
    blocks, each uniformly free or blocked.
    """

    row_breaks: np.ndarray
    col_breaks: np.ndarray
    row_start: np.ndarray
    row_end: np.ndarray
    col_start: np.ndarray
    col_end: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.row_breaks) - 1, len(self.col_breaks) - 1


def _runs(change: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    breaks = np.concatenate([[0], np.flatnonzero(change) + 1, [n]])
    block = np.repeat(np.arange(len(breaks) - 1), np.diff(breaks))
    return breaks, breaks[block], breaks[block + 1] - 1


def variable_grid(free: np.ndarray) -> VariableGrid:
    """Merge runs of identical rows and of identical columns of ``free``."""
    row_change = np.any(free[1:] != free[:-1], axis=1)
    col_change = np.any(free[:, 1:] != free[:, :-1], axis=0)
    rb, rs, re = _runs(row_change, free.shape[0])
    cb, cs, ce = _runs(col_change, free.shape[1])
    return VariableGrid(rb, cb, rs, re, cs, ce)


@warmer
def _warm() -> None:
    """Compile (or load) the component labelling with the argument types the planner passes (an
    :class:`~mtusp.area.Area`'s ``free`` is read-only, a type of its own to numba)."""
    free = np.ones((2, 2), dtype=bool)
    components(free)
    free.setflags(write=False)
    components(free)
