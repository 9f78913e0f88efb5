"""Convex covers of the free space by axis-aligned rectangles (the paper's Algorithm 2).

A rectangle is a block of cells ``rows r0..r1, columns c0..c1`` (inclusive),
all free. Its diameter is measured between the centres of its corner cells:
``hypot(r1 - r0, c1 - c0) * resolution_m <= R``, so a vehicle at any cell
centre inside it sees every cell of the rectangle (the rectangle is convex
and free). The maximal cover grows each rectangle from a yet-uncovered cell
until every side is stopped by an obstacle, the map edge or the diameter
bound; growth jumps whole blocks of the variable-sized grid, so an open hall
is a few steps, not thousands.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mtusp.grid import VariableGrid, variable_grid

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Rect:
    """Cells r0..r1 x c0..c1 (inclusive, r counted from the top row)."""

    r0: int
    r1: int
    c0: int
    c1: int

    @property
    def cell_count(self) -> int:
        """How many cells the rectangle holds."""
        return (self.r1 - self.r0 + 1) * (self.c1 - self.c0 + 1)

    def contains(self, r, c):
        return (self.r0 <= r) & (r <= self.r1) & (self.c0 <= c) & (c <= self.c1)

    def diameter_cells(self) -> float:
        return float(np.hypot(self.r1 - self.r0, self.c1 - self.c0))


@dataclass(frozen=True)
class Cover:
    """A cover of the target cells by free rectangles; ``kind`` is "maximal" or "disjoint"."""

    rects: tuple[Rect, ...]
    kind: str
    sensor_range_m: float
    resolution_m: float

    def __len__(self) -> int:
        return len(self.rects)

    def count(self, shape: tuple[int, int]) -> np.ndarray:
        """How many rectangles hold each cell."""
        cnt = np.zeros(shape, dtype=np.int32)
        for q in self.rects:
            cnt[q.r0:q.r1 + 1, q.c0:q.c1 + 1] += 1
        return cnt


class _Blocked:
    """O(1) emptiness test of obstacle cells in a rectangle, by 2-D prefix sums."""

    def __init__(self, free: np.ndarray) -> None:
        blocked = (~free).astype(np.int32)
        self.s = np.zeros((free.shape[0] + 1, free.shape[1] + 1), dtype=np.int32)
        self.s[1:, 1:] = blocked.cumsum(0).cumsum(1)

    def any(self, r0: int, r1: int, c0: int, c1: int) -> bool:
        s = self.s
        return bool(s[r1 + 1, c1 + 1] - s[r0, c1 + 1] - s[r1 + 1, c0] + s[r0, c0])


def _span_limit(other_span: int, max_d2: float) -> int:
    """The largest span (r1 - r0) allowed when the other side spans ``other_span`` cells."""
    if max_d2 == np.inf:
        return 1 << 40
    rest = max_d2 - other_span * other_span
    return -1 if rest < 0 else int(np.floor(np.sqrt(rest) + 1e-9))


@dataclass(frozen=True)
class _Side:
    """One side of a growing rectangle: which bound moves (index into [r0, r1, c0, c1]) and which way."""

    name: str
    edge: int  # the bound that moves
    opposite: int  # the bound on the other side of the same axis
    step: int  # -1: towards index 0, +1: away from it
    rows: bool  # True: the side moves along the rows (up/down)


# Sides take turns in this order.
_SIDES = (_Side("up", 0, 1, -1, True), _Side("right", 3, 2, +1, False),
          _Side("down", 1, 0, +1, True), _Side("left", 2, 3, -1, False))


def _extend(b: list[int], side: _Side, shape: tuple[int, int], max_d2: float, vg: VariableGrid,
            blocked: _Blocked, allowed: np.ndarray | None) -> int | None:
    """The new position of ``side``'s bound of rectangle ``b`` after one growth step, or None if stuck.

    The step reaches the next block boundary of the variable grid or as far
    as the diameter allows; if that stretch is not free, one row or column.
    """
    r0, r1, c0, c1 = b
    edge, opp, d = b[side.edge], b[side.opposite], side.step
    size = shape[0] if side.rows else shape[1]
    nxt = edge + d
    if not 0 <= nxt < size:
        return None
    lim = _span_limit(c1 - c0 if side.rows else r1 - r0, max_d2)
    if side.rows:
        block_end = vg.row_start[nxt] if d < 0 else vg.row_end[nxt]
    else:
        block_end = vg.col_start[nxt] if d < 0 else vg.col_end[nxt]
    reach = opp + d * lim
    new = max(int(block_end), reach) if d < 0 else min(int(block_end), reach)

    def free_stretch(new: int) -> bool:
        if d * (new - edge) <= 0:
            return False
        lo, hi = min(nxt, new), max(nxt, new)
        if side.rows:
            return not blocked.any(lo, hi, c0, c1) and (allowed is None or allowed[lo:hi + 1, c0:c1 + 1].all())
        return not blocked.any(r0, r1, lo, hi) and (allowed is None or allowed[r0:r1 + 1, lo:hi + 1].all())

    if free_stretch(new):
        return new
    new = nxt if d * (nxt - opp) <= lim else edge
    return new if free_stretch(new) else None


def grow(free: np.ndarray, seed: tuple[int, int], max_d2: float, vg: VariableGrid, blocked: _Blocked,
         allowed: np.ndarray | None = None) -> Rect:
    """Grow a rectangle from ``seed`` until every side is stopped.

    Sides take turns (up, right, down, left), each step reaching the next
    block boundary of the variable grid or as far as the diameter allows.
    ``allowed`` (for disjoint partitions) additionally restricts the cells.
    """
    b = [seed[0], seed[0], seed[1], seed[1]]  # r0, r1, c0, c1
    stuck = [False] * len(_SIDES)
    while not all(stuck):
        for k, side in enumerate(_SIDES):
            if stuck[k]:
                continue
            new = _extend(b, side, free.shape, max_d2, vg, blocked, allowed)
            if new is None:
                stuck[k] = True
                continue
            b[side.edge] = new
            # a side that grew may let the others grow again
            stuck = [s if j == k else False for j, s in enumerate(stuck)]
    return Rect(*b)


def _max_d2(sensor_range_m: float, resolution_m: float) -> float:
    if sensor_range_m <= 0:
        raise ValueError(f"sensor range {sensor_range_m:g} must be positive")
    if not np.isfinite(sensor_range_m):
        return np.inf
    return (sensor_range_m / resolution_m) ** 2 * (1 + 1e-12)


def maximal_cover(free: np.ndarray, targets: np.ndarray, sensor_range_m: float, resolution_m: float,
                  prune: bool = False) -> Cover:
    """Algorithm 2: maximal rectangles grown from uncovered target cells until all are covered.

    ``prune`` drops rectangles whose target cells all lie in other
    rectangles (the cover stays a cover of maximal sets, with fewer sets).
    """
    max_d2 = _max_d2(sensor_range_m, resolution_m)
    vg = variable_grid(free)
    blocked = _Blocked(free)
    covered = np.zeros(free.shape, dtype=bool)
    rects: list[Rect] = []
    order = np.flatnonzero(targets.ravel())
    w = free.shape[1]
    flat_cov = covered.ravel()
    for k in order:
        if flat_cov[k]:
            continue
        rect = grow(free, (int(k // w), int(k % w)), max_d2, vg, blocked)
        rects.append(rect)
        covered[rect.r0:rect.r1 + 1, rect.c0:rect.c1 + 1] = True
    if prune and rects:
        rects = _prune(rects, targets)
    log.debug("maximal cover: %d rectangles over %d target cells (variable grid %dx%d)",
              len(rects), int(targets.sum()), *vg.shape)
    return Cover(tuple(rects), "maximal", sensor_range_m, resolution_m)


def _prune(rects: list[Rect], targets: np.ndarray) -> list[Rect]:
    """Drop rectangles, smallest target share first, while every target cell stays covered."""
    cnt = np.zeros(targets.shape, dtype=np.int32)
    for q in rects:
        cnt[q.r0:q.r1 + 1, q.c0:q.c1 + 1] += 1
    share = [int(targets[q.r0:q.r1 + 1, q.c0:q.c1 + 1].sum()) for q in rects]
    keep = [True] * len(rects)
    for i in sorted(range(len(rects)), key=lambda i: (share[i], rects[i].cell_count)):
        q = rects[i]
        sub_t = targets[q.r0:q.r1 + 1, q.c0:q.c1 + 1]
        sub_c = cnt[q.r0:q.r1 + 1, q.c0:q.c1 + 1]
        if np.all(sub_c[sub_t] >= 2):
            keep[i] = False
            sub_c -= 1
    return [q for q, k in zip(rects, keep) if k]


def disjoint_cover(free: np.ndarray, targets: np.ndarray, sensor_range_m: float, resolution_m: float) -> Cover:
    """A disjoint partition of the target cells into rectangles (for the paper's Figure 5 comparison)."""
    max_d2 = _max_d2(sensor_range_m, resolution_m)
    vg = variable_grid(free)
    blocked = _Blocked(free)
    available = targets.copy()
    rects: list[Rect] = []
    w = free.shape[1]
    for k in np.flatnonzero(targets.ravel()):
        r, c = int(k // w), int(k % w)
        if not available[r, c]:
            continue
        rect = grow(free, (r, c), max_d2, vg, blocked, allowed=available)
        rects.append(rect)
        available[rect.r0:rect.r1 + 1, rect.c0:rect.c1 + 1] = False
    return Cover(tuple(rects), "disjoint", sensor_range_m, resolution_m)


def is_maximal(free: np.ndarray, rect: Rect, sensor_range_m: float, resolution_m: float) -> bool:
    """No side of ``rect`` can move out by one cell without leaving free space or exceeding R."""
    max_d2 = _max_d2(sensor_range_m, resolution_m)
    h, w = free.shape
    r0, r1, c0, c1 = rect.r0, rect.r1, rect.c0, rect.c1
    for nr0, nr1, nc0, nc1 in ((r0 - 1, r1, c0, c1), (r0, r1 + 1, c0, c1), (r0, r1, c0 - 1, c1), (r0, r1, c0, c1 + 1)):
        if nr0 < 0 or nc0 < 0 or nr1 >= h or nc1 >= w:
            continue
        if (nr1 - nr0) ** 2 + (nc1 - nc0) ** 2 > max_d2:
            continue
        if free[nr0:nr1 + 1, nc0:nc1 + 1].all():
            return False
    return True
