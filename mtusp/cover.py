"""Convex covers of the free space by axis-aligned rectangles (the paper's Algorithm 2).

A rectangle is a block of cells ``rows r0..r1, columns c0..c1`` (inclusive),
all free. Its diameter is measured between the centres of its corner cells:
``hypot(r1 - r0, c1 - c0) * resolution <= R``, so a vehicle at any cell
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
    def cells(self) -> int:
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
    sensor_range: float
    resolution: float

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


def grow(free: np.ndarray, seed: tuple[int, int], max_d2: float, vg: VariableGrid, blocked: _Blocked,
         allowed: np.ndarray | None = None) -> Rect:
    """Grow a rectangle from ``seed`` until every side is stopped.

    Sides take turns (up, right, down, left), each step reaching the next
    block boundary of the variable grid or as far as the diameter allows.
    ``allowed`` (for disjoint partitions) additionally restricts the cells.
    """
    h, w = free.shape
    r0 = r1 = seed[0]
    c0 = c1 = seed[1]
    stuck = [False, False, False, False]
    while not all(stuck):
        for side in range(4):
            if stuck[side]:
                continue
            if side == 0:  # up
                if r0 == 0:
                    stuck[side] = True
                    continue
                lim = _span_limit(c1 - c0, max_d2)
                new = max(int(vg.row_start[r0 - 1]), r1 - lim)
                if new >= r0 or blocked.any(new, r0 - 1, c0, c1) or (
                        allowed is not None and not allowed[new:r0, c0:c1 + 1].all()):
                    new = r0 - 1 if r1 - (r0 - 1) <= lim else r0
                    if new >= r0 or blocked.any(new, r0 - 1, c0, c1) or (
                            allowed is not None and not allowed[new:r0, c0:c1 + 1].all()):
                        stuck[side] = True
                        continue
                r0 = new
            elif side == 2:  # down
                if r1 == h - 1:
                    stuck[side] = True
                    continue
                lim = _span_limit(c1 - c0, max_d2)
                new = min(int(vg.row_end[r1 + 1]), r0 + lim)
                if new <= r1 or blocked.any(r1 + 1, new, c0, c1) or (
                        allowed is not None and not allowed[r1 + 1:new + 1, c0:c1 + 1].all()):
                    new = r1 + 1 if (r1 + 1) - r0 <= lim else r1
                    if new <= r1 or blocked.any(r1 + 1, new, c0, c1) or (
                            allowed is not None and not allowed[r1 + 1:new + 1, c0:c1 + 1].all()):
                        stuck[side] = True
                        continue
                r1 = new
            elif side == 3:  # left
                if c0 == 0:
                    stuck[side] = True
                    continue
                lim = _span_limit(r1 - r0, max_d2)
                new = max(int(vg.col_start[c0 - 1]), c1 - lim)
                if new >= c0 or blocked.any(r0, r1, new, c0 - 1) or (
                        allowed is not None and not allowed[r0:r1 + 1, new:c0].all()):
                    new = c0 - 1 if c1 - (c0 - 1) <= lim else c0
                    if new >= c0 or blocked.any(r0, r1, new, c0 - 1) or (
                            allowed is not None and not allowed[r0:r1 + 1, new:c0].all()):
                        stuck[side] = True
                        continue
                c0 = new
            else:  # right
                if c1 == w - 1:
                    stuck[side] = True
                    continue
                lim = _span_limit(r1 - r0, max_d2)
                new = min(int(vg.col_end[c1 + 1]), c0 + lim)
                if new <= c1 or blocked.any(r0, r1, c1 + 1, new) or (
                        allowed is not None and not allowed[r0:r1 + 1, c1 + 1:new + 1].all()):
                    new = c1 + 1 if (c1 + 1) - c0 <= lim else c1
                    if new <= c1 or blocked.any(r0, r1, c1 + 1, new) or (
                            allowed is not None and not allowed[r0:r1 + 1, c1 + 1:new + 1].all()):
                        stuck[side] = True
                        continue
                c1 = new
            # a side that grew may let the others grow again
            stuck = [s if k == side else False for k, s in enumerate(stuck)]
    return Rect(r0, r1, c0, c1)


def _max_d2(sensor_range: float, resolution: float) -> float:
    if sensor_range <= 0:
        raise ValueError(f"sensor range {sensor_range:g} must be positive")
    if not np.isfinite(sensor_range):
        return np.inf
    return (sensor_range / resolution) ** 2 * (1 + 1e-12)


def maximal_cover(free: np.ndarray, targets: np.ndarray, sensor_range: float, resolution: float,
                  prune: bool = False) -> Cover:
    """Algorithm 2: maximal rectangles grown from uncovered target cells until all are covered.

    ``prune`` drops rectangles whose target cells all lie in other
    rectangles (the cover stays a cover of maximal sets, with fewer sets).
    """
    max_d2 = _max_d2(sensor_range, resolution)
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
    return Cover(tuple(rects), "maximal", sensor_range, resolution)


def _prune(rects: list[Rect], targets: np.ndarray) -> list[Rect]:
    """Drop rectangles, smallest target share first, while every target cell stays covered."""
    cnt = np.zeros(targets.shape, dtype=np.int32)
    for q in rects:
        cnt[q.r0:q.r1 + 1, q.c0:q.c1 + 1] += 1
    share = [int(targets[q.r0:q.r1 + 1, q.c0:q.c1 + 1].sum()) for q in rects]
    keep = [True] * len(rects)
    for i in sorted(range(len(rects)), key=lambda i: (share[i], rects[i].cells)):
        q = rects[i]
        sub_t = targets[q.r0:q.r1 + 1, q.c0:q.c1 + 1]
        sub_c = cnt[q.r0:q.r1 + 1, q.c0:q.c1 + 1]
        if np.all(sub_c[sub_t] >= 2):
            keep[i] = False
            sub_c -= 1
    return [q for q, k in zip(rects, keep) if k]


def disjoint_cover(free: np.ndarray, targets: np.ndarray, sensor_range: float, resolution: float) -> Cover:
    """A disjoint partition of the target cells into rectangles (for the paper's Figure 5 comparison)."""
    max_d2 = _max_d2(sensor_range, resolution)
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
    return Cover(tuple(rects), "disjoint", sensor_range, resolution)


def is_maximal(free: np.ndarray, rect: Rect, sensor_range: float, resolution: float) -> bool:
    """No side of ``rect`` can move out by one cell without leaving free space or exceeding R."""
    max_d2 = _max_d2(sensor_range, resolution)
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
