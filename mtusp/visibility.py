"""Line of sight on an occupancy grid, and the independent check of a plan.

A segment is free when every cell whose closed square it touches is free:
it may not cross an obstacle cell, graze its corner, or squeeze through the
shared corner of two diagonal obstacle cells. Outside the map is blocked.
p sees q when |p - q| <= R and the segment p-q is free; cells count by their
centres. Work is in continuous grid coordinates: u along the columns (cell c
spans [c, c + 1]), v down the rows (row r spans [r, r + 1]).

Sight from a cell centre is the same pattern for every cell: the cells each
target's segment touches are worked out once per range (a sight template, by
the same strip walk) and then only looked up, which makes the viewpoints'
visibility and the plan check about 15 times faster. Other viewers walk the
strips directly.

This module knows nothing of covers or routes: it checks any set of
waypoints against the grid itself.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from mtusp.area import Area
from mtusp.jit import kernel, warmer

_EPS = 1e-9
_TEMPLATE_MAX_REACH = 64.0  # cells; a sight template beyond this grows past ~20 MB


def _snap(x: np.ndarray) -> np.ndarray:
    rounded = np.round(x)
    return np.where(np.abs(x - rounded) < _EPS, rounded, x)


def _strip_cells(u0, v0, u1: np.ndarray, v1: np.ndarray):
    """The cells that segments (u0, v0) -> (u1[i], v1[i]) touch, for segments with |du| >= |dv|.

    Each segment is cut into the column strips it spans; within a strip it
    spans at most one cell of height, so it touches at most three rows there.
    Returns ``(r, c, touch)``, each of shape (n, steps, 3): segment i touches
    cell (r, c) wherever ``touch``; elsewhere r and c may point anywhere.
    The one copy of the rule that :func:`_free_many` and the sight template use.
    """
    u0 = np.broadcast_to(np.asarray(u0, dtype=float), np.shape(u1))
    v0 = np.broadcast_to(np.asarray(v0, dtype=float), np.shape(u1))
    du = u1 - u0
    umin = np.minimum(u0, u1)
    umax = np.maximum(u0, u1)
    c_lo = np.ceil(_snap(umin)).astype(np.int64) - 1
    c_hi = np.floor(_snap(umax)).astype(np.int64)
    safe = np.where(du != 0, du, 1.0)
    slope = np.where(du != 0, (v1 - v0) / safe, 0.0)
    steps = int((c_hi - c_lo + 1).max()) if len(u1) else 0
    c = c_lo[:, None] + np.arange(steps)[None, :]
    active = c <= c_hi[:, None]
    a = np.maximum(c, umin[:, None])
    b = np.minimum(c + 1, umax[:, None])
    va = v0[:, None] + (a - u0[:, None]) * slope[:, None]
    vb = v0[:, None] + (b - u0[:, None]) * slope[:, None]
    r_lo = np.ceil(_snap(np.minimum(va, vb))).astype(np.int64) - 1
    r_hi = np.floor(_snap(np.maximum(va, vb))).astype(np.int64)
    r = r_lo[..., None] + np.arange(3)
    touch = active[..., None] & (r <= r_hi[..., None])
    return r, np.broadcast_to(c[..., None], r.shape), touch


def _free_many(blocked: np.ndarray, u0, v0, u1: np.ndarray, v1: np.ndarray) -> np.ndarray:
    """Which segments (u0, v0) -> (u1[i], v1[i]) touch no blocked cell, for segments with |du| >= |dv|.

    ``u0``, ``v0``: one start for every segment (sight from a point) or one per segment
    (the chords of a driven path, :mod:`mtusp.swept`). ``blocked`` is padded by one
    cell on each side (so indices shift by one), or the transpose of such a grid.
    The rule of :func:`_strip_cells`, segment by segment in compiled code (:func:`_segments_free`).
    """
    n = len(u1)
    ok = np.ones(n, dtype=bool)
    if n == 0:
        return ok
    # fresh, writable, contiguous copies: one compiled signature whatever the caller passes
    u0 = np.array(np.broadcast_to(np.asarray(u0, dtype=float), np.shape(u1)))
    v0 = np.array(np.broadcast_to(np.asarray(v0, dtype=float), np.shape(u1)))
    u1 = np.array(u1, dtype=float)
    v1 = np.array(v1, dtype=float)
    transposed = bool(not blocked.flags.c_contiguous and blocked.T.flags.c_contiguous)
    grid = blocked.T if transposed else blocked
    if not (grid.flags.c_contiguous and grid.flags.writeable and grid.dtype == np.bool_):
        grid = np.array(grid, dtype=np.bool_)
    _segments_free(grid, transposed, u0, v0, u1, v1, ok)
    return ok


@kernel
def _snapped(x):
    r = math.floor(x + 0.5)
    return float(r) if abs(x - r) < _EPS else x


@kernel
def _segments_free(grid, transposed, u0, v0, u1, v1, out):
    """``out[i]``: segment i touches no blocked cell of ``grid`` (``grid.T`` when ``transposed``): for each
    column strip it spans, the (at most three) rows it touches there, as :func:`_strip_cells` says."""
    if transposed:
        hmax, wmax = grid.shape[1] - 2, grid.shape[0] - 2
    else:
        hmax, wmax = grid.shape[0] - 2, grid.shape[1] - 2
    for i in range(len(u1)):
        a0, b0, a1, b1 = u0[i], v0[i], u1[i], v1[i]
        du = a1 - a0
        umin, umax = min(a0, a1), max(a0, a1)
        c_lo = math.ceil(_snapped(umin)) - 1
        c_hi = math.floor(_snapped(umax))
        slope = (b1 - b0) / du if du != 0 else 0.0
        free = True
        for c in range(c_lo, c_hi + 1):
            a = max(float(c), umin)
            b = min(float(c + 1), umax)
            va = b0 + (a - a0) * slope
            vb = b0 + (b - a0) * slope
            r_lo = math.ceil(_snapped(min(va, vb))) - 1
            r_hi = math.floor(_snapped(max(va, vb)))
            cc = min(max(c, -1), wmax) + 1
            for r in range(r_lo, min(r_lo + 2, r_hi) + 1):
                rr = min(max(r, -1), hmax) + 1
                if grid[cc, rr] if transposed else grid[rr, cc]:
                    free = False
                    break
            if not free:
                break
        out[i] = free


@dataclass(frozen=True)
class _SightTemplate:
    """Sight from a cell centre, the same for every cell: the target offsets within ``reach``
    (cells, centre to centre) and, per target, the flat window offsets of the cells its
    segment touches. The window is (2 * half + 1) cells square, centred on the viewer."""

    half: int
    target_dr: np.ndarray
    target_dc: np.ndarray
    touched: np.ndarray  # flat window indices, target after target
    starts: np.ndarray  # where each target's run of ``touched`` begins


@functools.lru_cache(maxsize=8)
def _sight_template(reach: float) -> _SightTemplate:
    half = int(np.ceil(reach)) + 1
    dr, dc = np.mgrid[-half:half + 1, -half:half + 1]
    dr, dc = dr.ravel(), dc.ravel()
    near = dr * dr + dc * dc <= reach * reach * (1 + 1e-12) + 1e-12
    dr, dc = dr[near], dc[near]
    side = 2 * half + 1
    u0 = v0 = half + 0.5  # the viewer's centre in window coordinates
    u1, v1 = dc + half + 0.5, dr + half + 0.5
    runs: list[np.ndarray] = [np.empty(0, dtype=np.int64)] * len(dr)
    xmajor = np.abs(dc) >= np.abs(dr)
    for major, (a0, b0, a1, b1, flip) in ((xmajor, (u0, v0, u1, v1, False)), (~xmajor, (v0, u0, v1, u1, True))):
        idx = np.flatnonzero(major)
        if not len(idx):
            continue
        r, c, touch = _strip_cells(a0, b0, a1[idx].astype(float), b1[idx].astype(float))
        if flip:
            r, c = c, r
        flat = np.where(touch, r * side + c, -1)
        for k, i in enumerate(idx):
            cells = flat[k][flat[k] >= 0]
            runs[i] = np.unique(cells)
    lengths = np.array([len(x) for x in runs], dtype=np.int64)
    starts = np.zeros(len(runs), dtype=np.int64)
    starts[1:] = np.cumsum(lengths)[:-1]
    return _SightTemplate(half, dr.astype(np.int64), dc.astype(np.int64),
                          np.concatenate(runs).astype(np.int64), starts)


def _at_centre(u, v) -> np.ndarray:
    """Whether grid coordinates (u, v) are a cell centre (where the sight template applies)."""
    u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    return (np.abs(u - np.floor(u) - 0.5) < _EPS) & (np.abs(v - np.floor(v) - 0.5) < _EPS)


def _visible_from_centre(free: np.ndarray, r0: int, c0: int, reach: float, mask: np.ndarray,
                         candidates: np.ndarray | None) -> None:
    """``visible_from`` for a viewer at the centre of cell (r0, c0), by the sight template."""
    t = _sight_template(reach)
    cand = _NO_CANDIDATES if candidates is None else np.ascontiguousarray(candidates, dtype=bool)
    _template_sight(np.ascontiguousarray(free, dtype=bool), int(r0), int(c0), t.half, t.touched, t.starts,
                    t.target_dr, t.target_dc, cand, candidates is not None, mask)


_NO_CANDIDATES = np.ones((1, 1), dtype=bool)


@kernel
def _template_sight(free, r0, c0, half, touched, starts, target_dr, target_dc, candidates, use_candidates, mask):
    """Set ``mask`` at each target of the template whose touched cells (window-flat indices, the
    window centred on (r0, c0)) are all free and on the map; with ``use_candidates`` only at candidates."""
    h, w = free.shape
    side = 2 * half + 1
    top, left = r0 - half, c0 - half
    n = len(starts)
    for i in range(n):
        rr, cc = target_dr[i] + r0, target_dc[i] + c0
        if rr < 0 or rr >= h or cc < 0 or cc >= w or (use_candidates and not candidates[rr, cc]):
            continue
        end = starts[i + 1] if i + 1 < n else len(touched)
        ok = True
        for j in range(starts[i], end):
            r = top + touched[j] // side
            c = left + touched[j] % side
            if r < 0 or r >= h or c < 0 or c >= w or not free[r, c]:
                ok = False
                break
        if ok:
            mask[rr, cc] = True


def free_segments(free: np.ndarray, u0: float, v0: float, u1, v1, *, blocked: np.ndarray | None = None
                  ) -> np.ndarray:
    """For one start point and many end points (grid coordinates), which segments are free.

    ``blocked``: :func:`padded_blocked` of ``free``, for callers that test many times on one grid."""
    return segments_free(padded_blocked(free) if blocked is None else blocked, u0, v0, u1, v1)


def segments_free(blocked: np.ndarray, u0, v0, u1, v1) -> np.ndarray:
    """Which segments (u0, v0) -> (u1[i], v1[i]) are free on ``blocked`` (:func:`padded_blocked`); the
    start is one point for all or one per segment. Steep segments are tested on the transposed grid."""
    u1 = np.atleast_1d(np.asarray(u1, dtype=float))
    v1 = np.atleast_1d(np.asarray(v1, dtype=float))
    u0 = np.broadcast_to(np.asarray(u0, dtype=float), u1.shape)
    v0 = np.broadcast_to(np.asarray(v0, dtype=float), u1.shape)
    out = np.empty(len(u1), dtype=bool)
    xmajor = np.abs(u1 - u0) >= np.abs(v1 - v0)
    out[xmajor] = _free_many(blocked, u0[xmajor], v0[xmajor], u1[xmajor], v1[xmajor])
    ymajor = ~xmajor
    out[ymajor] = _free_many(blocked.T, v0[ymajor], u0[ymajor], v1[ymajor], u1[ymajor])
    return out


def padded_blocked(free: np.ndarray) -> np.ndarray:
    """The blocked cells, padded by one blocked cell on each side (what the segment tests index)."""
    return np.pad(~np.asarray(free, dtype=bool), 1, constant_values=True)


def segment_free(area: Area, p, q) -> bool:
    """Whether the straight segment between map-frame points p and q lies in free space."""
    u0, v0 = area.to_grid(p[0], p[1])
    u1, v1 = area.to_grid(q[0], q[1])
    return bool(free_segments(area.free, float(u0), float(v0), [float(u1)], [float(v1)])[0])


def visible_from(area: Area, point, sensor_range_m: float, candidates: np.ndarray | None = None) -> np.ndarray:
    """Bool mask of the free cells whose centres ``point`` sees (within range, free line of sight).

    ``candidates`` (bool mask) restricts which cells are tested.
    """
    h, w = area.shape
    res = area.resolution
    u0, v0 = (float(t) for t in area.to_grid(point[0], point[1]))
    mask = np.zeros((h, w), dtype=bool)
    reach = np.inf if not np.isfinite(sensor_range_m) else sensor_range_m / res
    r_lo = 0 if reach == np.inf else max(0, int(np.floor(v0 - reach - 1)))
    r_hi = h if reach == np.inf else min(h, int(np.ceil(v0 + reach + 1)))
    c_lo = 0 if reach == np.inf else max(0, int(np.floor(u0 - reach - 1)))
    c_hi = w if reach == np.inf else min(w, int(np.ceil(u0 + reach + 1)))
    if r_lo >= r_hi or c_lo >= c_hi:
        return mask
    if reach <= _TEMPLATE_MAX_REACH and _at_centre(u0, v0):
        _visible_from_centre(area.free, int(np.floor(v0)), int(np.floor(u0)), float(reach), mask, candidates)
        return mask
    window = area.free[r_lo:r_hi, c_lo:c_hi]
    if candidates is not None:
        window = window & candidates[r_lo:r_hi, c_lo:c_hi]
    rr, cc = np.nonzero(window)
    rr += r_lo
    cc += c_lo
    uc, vc = cc + 0.5, rr + 0.5
    if reach != np.inf:
        near = (uc - u0) ** 2 + (vc - v0) ** 2 <= reach * reach * (1 + 1e-12) + 1e-12
        rr, cc, uc, vc = rr[near], cc[near], uc[near], vc[near]
    ok = free_segments(area.free, u0, v0, uc, vc)
    mask[rr[ok], cc[ok]] = True
    return mask


def seen_mask(area: Area, points, sensor_range_m: float, targets: np.ndarray | None = None) -> np.ndarray:
    """Cells seen from any of ``points`` (an (n, 2) array of map-frame metres).

    With ``targets`` only those cells are tested, and a cell already seen is
    not tested again from later points.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts):  # cell centres first (the sight template is fast); the union does not depend on the order
        centre = _at_centre(*area.to_grid(pts[:, 0], pts[:, 1]))
        pts = np.concatenate([pts[centre], pts[~centre]])
    todo = area.free.copy() if targets is None else (targets & area.free)
    seen = np.zeros(area.shape, dtype=bool)
    for p in pts:
        if not todo.any():
            break
        vis = visible_from(area, p, sensor_range_m, todo)
        seen |= vis
        todo &= ~vis
    return seen


@dataclass(frozen=True)
class VerificationReport:
    """The outcome of checking a plan against the grid."""

    target_cells: int
    covered_cells: int
    unreachable_cells: int
    blocked_segments: tuple[tuple[str, int], ...]
    points_outside: tuple[tuple[str, int], ...]

    @property
    def coverage(self) -> float:
        return 1.0 if self.target_cells == 0 else self.covered_cells / self.target_cells

    @property
    def ok(self) -> bool:
        return (self.covered_cells == self.target_cells and not self.blocked_segments
                and not self.points_outside)

    def summary(self) -> str:
        text = (f"coverage {100 * self.coverage:.2f}% ({self.covered_cells}/{self.target_cells} reachable free cells)")
        if self.unreachable_cells:
            text += f", {self.unreachable_cells} free cells unreachable (left out)"
        if self.blocked_segments:
            text += f", {len(self.blocked_segments)} segments cross obstacles"
        if self.points_outside:
            text += f", {len(self.points_outside)} waypoints outside free space"
        return text + ("; plan verified" if self.ok else "; PLAN INVALID")

    def to_json(self) -> dict:
        return {"ok": self.ok, "coverage": self.coverage, "target_cells": self.target_cells,
                "covered_cells": self.covered_cells, "unreachable_cells": self.unreachable_cells,
                "blocked_segments": [list(s) for s in self.blocked_segments],
                "points_outside": [list(s) for s in self.points_outside]}


def verify(area: Area, paths: dict[str, np.ndarray], sensor_range_m: float, targets: np.ndarray,
           unreachable_cells: int = 0) -> VerificationReport:
    """Check waypoint paths: every segment free, every ``targets`` cell seen from some waypoint."""
    blocked: list[tuple[str, int]] = []
    outside: list[tuple[str, int]] = []
    grid_blocked = padded_blocked(area.free)
    for vid, wps in paths.items():
        wps = np.asarray(wps, dtype=float).reshape(-1, 2)
        for k, (x, y) in enumerate(wps):
            u, v = area.to_grid(x, y)
            r, c = int(np.floor(v)), int(np.floor(u))
            if not (0 <= r < area.height and 0 <= c < area.width and area.free[r, c]):
                outside.append((vid, k))
        if len(wps) >= 2:  # every segment at once, by the same rule as segment_free
            uv = np.stack([np.asarray(t, dtype=float) for t in area.to_grid(wps[:, 0], wps[:, 1])], axis=1)
            ok = segments_free(grid_blocked, uv[:-1, 0], uv[:-1, 1], uv[1:, 0], uv[1:, 1])
            blocked.extend((vid, int(k)) for k in np.flatnonzero(~ok))
    allpts = np.concatenate([np.asarray(w, dtype=float).reshape(-1, 2) for w in paths.values()]) \
        if paths else np.zeros((0, 2))
    seen = seen_mask(area, allpts, sensor_range_m, targets)
    return VerificationReport(int(targets.sum()), int((seen & targets).sum()), int(unreachable_cells),
                              tuple(blocked), tuple(outside))


@warmer
def _warm() -> None:
    """Compile (or load) the sight kernels with the argument types the planner passes (an
    :class:`~mtusp.area.Area`'s ``free`` is read-only, a type of its own to numba)."""
    free = np.ones((3, 3), dtype=bool)
    for _ in range(2):
        _visible_from_centre(free, 1, 1, 1.0, np.zeros((3, 3), dtype=bool), None)
        free.setflags(write=False)
    blocked = padded_blocked(np.ones((3, 3), dtype=bool))
    for grid in (blocked, blocked.T):
        _free_many(grid, 0.5, 0.5, np.array([2.5]), np.array([1.5]))
        _free_many(grid, np.array([0.5]), np.array([0.5]), np.array([2.5]), np.array([1.5]))
