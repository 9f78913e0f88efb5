"""Candidate viewpoints on a lattice over all reachable free cells, what each sees, and a greedy cover.

Candidates are the reachable cells on lattices of stride ``4s``, ``2s``, ``s``
(``s = max(1, floor(R / (4 * cell)))``), coarsest first, and on small maps
every cell, plus ``extra`` cells when given. Each lattice is centred in its
blocks (offset half its stride), so the lattices interleave rather than nest:
their union offers positions a single lattice would not. Each
candidate's view (the target cells whose centres it sees, by the verifier's
rule :func:`mtusp.visibility.visible_from`) is computed once, coarse levels
first, until a deadline: a finer level only adds choice. Targets no computed
candidate sees become candidates themselves, so the table always covers every
target.

The table keeps the views twice: as a CSR list of target ids per candidate
(coverage counts) and as a dense bit matrix (does candidate q see all of
these cells?), ``candidates x targets`` booleans.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from mtusp.area import Area
from mtusp.visibility import visible_from

log = logging.getLogger(__name__)

DENSE_LIMIT = 4e8  # most candidate x target booleans kept (bytes)


@dataclass(frozen=True, kw_only=True)
class ViewTable:
    """Candidate cells and the target cells each sees (target ids index ``target_cells``)."""

    cells: np.ndarray  # (K, 2) rows and columns of the candidates
    target_cells: np.ndarray  # (T, 2)
    target_id: np.ndarray  # map shape: id of each target cell, -1 elsewhere
    indptr: np.ndarray  # CSR over candidates
    indices: np.ndarray  # target ids
    dense: np.ndarray  # (K, T) bool: dense[q, t] when candidate q sees target t
    viewers_indptr: np.ndarray  # CSR over targets: the transpose of (indptr, indices)
    viewers: np.ndarray  # candidate ids
    stride: int
    levels: tuple[int, ...]  # candidates added by each lattice level (then the singletons)
    complete: bool  # every planned level was viewed before the deadline

    @property
    def n(self) -> int:
        return len(self.cells)

    def view(self, q: int) -> np.ndarray:
        return self.indices[self.indptr[q]:self.indptr[q + 1]]


def lattice_stride(sensor_range_m: float, cell_m: float) -> int:
    """The base lattice stride ``max(1, floor(R / (4 * cell)))`` (R infinite: 8 cells)."""
    if not math.isfinite(sensor_range_m):
        return 8
    return max(1, int(math.floor(sensor_range_m / (4.0 * cell_m))))


def lattice_levels(targets: np.ndarray, stride: int, *, finest: int | None = None) -> list[np.ndarray]:
    """Target cells on lattices of stride 4s, 2s, s (and ``finest`` if smaller), each centred in its blocks;
    each level only the cells no coarser level has."""
    strides = [4 * stride, 2 * stride, stride]
    if finest is not None and finest < stride:
        strides.append(finest)
    taken = np.zeros_like(targets)
    out = []
    for s in strides:
        on = np.zeros_like(targets)
        off = s // 2 if s > 1 else 0  # centred in its block
        on[off::s, off::s] = True
        new = targets & on & ~taken
        taken |= new
        out.append(np.argwhere(new))
    return out


def build_views(area: Area, targets: np.ndarray, sensor_range_m: float, *, deadline: float | None,
                extra: np.ndarray | None = None, fine: bool | None = None, extra_cost_s: float = 0.0,
                exact_rows: tuple[int, float] = (0, 0.0), view_limit: int | None = None,
                sites: np.ndarray | None = None) -> ViewTable:
    """The view table of the lattice candidates (coarse first, until ``deadline``) and ``extra`` cells.

    A candidate of a level after the first is added only while the projected
    time, with ``extra_cost_s`` more per candidate for what follows (its
    distances; ``exact_rows`` = (n, s): s instead while there are at most n
    candidates, whose distances are whole rows), stays before ``deadline``; and,
    given ``view_limit`` (a replay of a plan whose deadline stopped here), while
    fewer than that many are viewed. ``sites`` (a mask; None: every target cell): the only cells a
    candidate may be at (a car's, :mod:`mtusp.carsites`); a target no site sees stays its own candidate.
    """
    stride = lattice_stride(sensor_range_m, area.resolution)
    t_count = int(targets.sum())
    if fine is None:  # every cell a candidate when that stays cheap
        fine = t_count <= 1500
    levels = lattice_levels(targets if sites is None else targets & sites, stride, finest=1 if fine else None)
    if extra is not None and len(extra):
        ex = np.asarray(extra, dtype=np.int64).reshape(-1, 2)
        ex = ex[targets[ex[:, 0], ex[:, 1]]]
        levels.insert(2, ex)  # after the two coarse levels
    views = _Views(area, targets, sensor_range_m)

    def over(li: int) -> bool:
        """Whether a candidate of level ``li`` comes too late (the first level always gets viewed)."""
        n = len(views.cells)
        return li >= 1 and ((view_limit is not None and n >= view_limit) or (
            deadline is not None and time.monotonic() + n * (
                exact_rows[1] if n <= exact_rows[0] else extra_cost_s) > deadline))

    counts, complete = [], True
    for li, level in enumerate(levels):
        before = len(views.cells)
        for r, c in level.tolist():
            if over(li):
                complete = False
                break
            if (r, c) not in views.index:
                views.add(r, c)
        counts.append(len(views.cells) - before)
        if not complete:
            break
    counts += [0] * (len(levels) - len(counts))
    counts.append(views.add_unseen(sites))
    return views.table(stride, tuple(counts), complete)


class _Views:
    """The view table as it is being built: candidates, what each sees, which targets some candidate sees."""

    def __init__(self, area: Area, targets: np.ndarray, sensor_range_m: float) -> None:
        self.area, self.targets, self.sensor_range_m = area, targets, sensor_range_m
        self.target_cells = np.argwhere(targets)
        self.target_id = np.full(targets.shape, -1, dtype=np.int64)
        self.target_id[self.target_cells[:, 0], self.target_cells[:, 1]] = np.arange(len(self.target_cells))
        self.seen_any = np.zeros(len(self.target_cells), dtype=bool)
        self.cells: list[tuple[int, int]] = []
        self.views: list[np.ndarray] = []
        self.index: set[tuple[int, int]] = set()
        self._depth: np.ndarray | None = None   # distance to the obstacles, when a site is chosen

    def add(self, r: int, c: int) -> None:
        """Cell (r, c) as a candidate, with the targets it sees (the verifier's rule)."""
        x, y = self.area.cell_center(r, c)
        v = self.target_id[visible_from(self.area, (float(x), float(y)), self.sensor_range_m, self.targets)]
        v = v[v >= 0]
        self.cells.append((r, c))
        self.index.add((r, c))
        self.views.append(np.sort(v))
        self.seen_any[v] = True

    def add_unseen(self, sites: np.ndarray | None = None) -> int:
        """Each target no candidate sees becomes one (it sees itself, unless it is a sliver); how many.
        With ``sites``, the site that sees it and is farthest from the obstacles is taken instead, where one does."""
        before = len(self.cells)
        left = np.flatnonzero(~self.seen_any)
        while len(left):
            t = int(left[0])
            r, c = (int(v) for v in self.target_cells[t])
            if sites is not None:
                r, c = self._site_seeing(r, c, sites)
            if (r, c) in self.index:
                self.seen_any[t] = True  # cannot happen for a free target cell; guard against a loop
            else:
                self.add(r, c)
            left = np.flatnonzero(~self.seen_any)
        return len(self.cells) - before

    def _site_seeing(self, r: int, c: int, sites: np.ndarray) -> tuple[int, int]:
        """The site seeing target cell (r, c) farthest from the obstacles (sight is symmetric between cell
        centres), or (r, c) itself when no site sees it."""
        from scipy import ndimage

        if self._depth is None:
            self._depth = ndimage.distance_transform_edt(np.pad(self.area.free, 1))[1:-1, 1:-1]
        x, y = self.area.cell_center(r, c)
        seeing = visible_from(self.area, (float(x), float(y)), self.sensor_range_m, sites)
        if not seeing.any():   # (no candidate sees the target, so none of these is a candidate yet)
            return r, c
        k = int(np.argmax(np.where(seeing, self._depth, -1.0)))
        return divmod(k, seeing.shape[1])

    def table(self, stride: int, levels: tuple[int, ...], complete: bool) -> ViewTable:
        """The finished table: the views as CSR both ways and as the dense bit matrix."""
        views, target_cells = self.views, self.target_cells
        k = len(self.cells)
        indptr = np.zeros(k + 1, dtype=np.int64)
        indptr[1:] = np.cumsum([len(v) for v in views])
        indices = np.concatenate(views) if views else np.zeros(0, dtype=np.int64)
        if k * len(target_cells) > DENSE_LIMIT:
            raise MemoryError(f"{k} candidates x {len(target_cells)} targets is too large a view table")
        dense = np.zeros((k, len(target_cells)), dtype=bool)
        owner = np.repeat(np.arange(k, dtype=np.int64), np.diff(indptr))
        dense[owner, indices] = True
        viewers_indptr = np.zeros(len(target_cells) + 1, dtype=np.int64)
        viewers_indptr[1:] = np.cumsum(np.bincount(indices, minlength=len(target_cells)))
        return ViewTable(cells=np.array(self.cells, dtype=np.int64).reshape(-1, 2), target_cells=target_cells,
                         target_id=self.target_id, indptr=indptr, indices=indices.astype(np.int64), dense=dense,
                         viewers_indptr=viewers_indptr, viewers=owner[np.argsort(indices, kind="stable")],
                         stride=stride, levels=levels, complete=complete)


def greedy_cover(table: ViewTable, seen: np.ndarray, *, weight: np.ndarray | None = None) -> list[int]:
    """Lazy greedy set cover of the targets not ``seen`` yet: most new cells (times ``weight``) first."""
    covered = seen.copy()
    w = np.ones(table.n) if weight is None else weight
    heap = [(-len(table.view(q)) * float(w[q]), q) for q in range(table.n)]
    heapq.heapify(heap)
    picked: list[int] = []
    while heap and not covered.all():
        _, q = heapq.heappop(heap)
        v = table.view(q)
        gain = int((~covered[v]).sum()) * float(w[q])
        if gain <= 0:
            continue
        if heap and gain < -heap[0][0]:
            heapq.heappush(heap, (-gain, q))
            continue
        picked.append(q)
        covered[v] = True
    return picked
