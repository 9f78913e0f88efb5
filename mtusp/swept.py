"""Geometry of a driven path against the planning grid: free chords and clearance.

Everything here works in continuous grid coordinates (u along the columns, v down
the rows, one unit a cell), like :mod:`mtusp.visibility`, whose rule it shares: a
chord is free when every cell whose closed square it touches is free (outside the
map is blocked). The planning grid is the free space of the robot's centre (the
map inflated by the robot's radius), so a chain of free chords is a path whose
swept disc stays in free space. Clearance is the Euclidean distance from a point or
chord to the nearest blocked square (or the map's edge).
"""

from __future__ import annotations

import math

import numpy as np

from mtusp.jit import kernel, warmer
from mtusp.visibility import padded_blocked, segments_free


def chords_free(blocked: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """For a polyline ``uv`` (n, 2) in grid coordinates, which of its n - 1 chords are free.

    ``blocked`` comes from :func:`padded_blocked`.
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    if len(uv) < 2:
        return np.ones(0, dtype=bool)
    return pairs_free(blocked, uv[:-1], uv[1:])


def pairs_free(blocked: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Which chords p[i] -> q[i] (grid coordinates) are free."""
    p = np.asarray(p, dtype=float).reshape(-1, 2)
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    return segments_free(blocked, p[:, 0], p[:, 1], q[:, 0], q[:, 1])


class Clearance:
    """Distances from points and chords to the blocked squares of one grid (in cells)."""

    def __init__(self, free: np.ndarray, reach_cells: float):
        self.free = np.asarray(free, dtype=bool)
        self.blocked = padded_blocked(self.free)
        self.reach = float(reach_cells)
        self.k = int(np.ceil(self.reach)) + 1

    def points(self, uv: np.ndarray) -> np.ndarray:
        """Distance of each point to the nearest blocked square, capped at ``reach`` (+1 cell)."""
        uv = np.ascontiguousarray(np.asarray(uv, dtype=float).reshape(-1, 2))
        out = np.empty(len(uv))
        _points_nearest(self.blocked, self.k, self.reach + 1.0, uv, out)
        return out

    def chord(self, p: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(distance, nearest obstacle point, nearest chord point) of the chord p-q; assumes it is free.

        The blocked squares within ``k`` cells of the chord's box, nearest first to the chord's ends,
        then by their corners to the chord (:func:`_chord_nearest`, compiled)."""
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        k = self.k
        h, w = self.free.shape
        c0 = max(int(np.floor(min(p[0], q[0]))) - k, -1)
        c1 = min(int(np.floor(max(p[0], q[0]))) + k, w)
        r0 = max(int(np.floor(min(p[1], q[1]))) - k, -1)
        r1 = min(int(np.floor(max(p[1], q[1]))) + k, h)
        found, d, ox, oy, mx, my = _chord_nearest(self.blocked, c0, c1, r0, r1, float(p[0]), float(p[1]),
                                                  float(q[0]), float(q[1]))
        if not found:
            return self.reach + 1.0, p.copy(), p.copy()
        return float(d), np.array([ox, oy]), np.array([mx, my])


@kernel
def _points_nearest(blocked, k, cap, uv, out):
    """``out[i]``: the distance from point ``uv[i]`` to the nearest blocked square among the
    (2k + 1)^2 around its cell (beyond the padded grid's ring: blocked), capped at ``cap``."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    for i in range(len(uv)):
        u, v = uv[i, 0], uv[i, 1]
        cu, rv = math.floor(u), math.floor(v)
        best = np.inf
        for dr in range(-k, k + 1):
            r = rv + dr
            rr = min(max(r, -1), h) + 1
            dy = max(max(r - v, 0.0), v - (r + 1))
            for dc in range(-k, k + 1):
                c = cu + dc
                if blocked[rr, min(max(c, -1), w) + 1]:
                    dx = max(max(c - u, 0.0), u - (c + 1))
                    d = math.hypot(dx, dy)
                    if d < best:
                        best = d
        out[i] = min(cap, best)


@kernel
def _chord_nearest(blocked, c0, c1, r0, r1, px, py, qx, qy):
    """The blocked squares (lower-left corner (c, r), rows r0..r1 and columns c0..c1 of the grid padded
    by one) nearest the chord p-q: first each end to every square, then every square's corners to the
    chord, each in row-major order, the first of equal distances kept. Returns (any square, distance,
    obstacle point, chord point)."""
    best, ox, oy, mx, my = np.inf, px, py, px, py
    found = False
    for end in range(2):
        ex, ey = (px, py) if end == 0 else (qx, qy)
        lo, lx, ly = np.inf, 0.0, 0.0
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                if blocked[r + 1, c + 1]:
                    found = True
                    sx = min(max(ex, float(c)), float(c) + 1)
                    sy = min(max(ey, float(r)), float(r) + 1)
                    d = math.hypot(sx - ex, sy - ey)
                    if d < lo:
                        lo, lx, ly = d, sx, sy
        if lo < best:
            best, ox, oy, mx, my = lo, lx, ly, ex, ey
    if not found:
        return False, best, ox, oy, mx, my
    dx, dy = qx - px, qy - py
    ll = dx * dx + dy * dy
    lo, lx, ly, lmx, lmy = np.inf, 0.0, 0.0, 0.0, 0.0
    for corner in range(4):
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                if blocked[r + 1, c + 1]:
                    cx = float(c) + (1.0 if corner % 2 else 0.0)
                    cy = float(r) + (1.0 if corner >= 2 else 0.0)
                    t = 0.0 if ll == 0 else min(max(((cx - px) * dx + (cy - py) * dy) / ll, 0.0), 1.0)
                    tx, ty = px + t * dx, py + t * dy
                    d = math.hypot(cx - tx, cy - ty)
                    if d < lo:
                        lo, lx, ly, lmx, lmy = d, cx, cy, tx, ty
    if lo < best:
        best, ox, oy, mx, my = lo, lx, ly, lmx, lmy
    return True, best, ox, oy, mx, my


@warmer
def _warm() -> None:
    """Compile (or load) the clearance searches with the argument types the planner passes."""
    clearance = Clearance(np.ones((3, 3), dtype=bool), 1.0)
    clearance.chord(np.array([0.5, 0.5]), np.array([1.5, 2.5]))
    clearance.points(np.array([[0.5, 0.5]]))
