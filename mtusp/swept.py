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

import numpy as np

def _chords_free_major(blocked: np.ndarray, u0, v0, u1, v1) -> np.ndarray:
    """Chords (u0[i], v0[i]) -> (u1[i], v1[i]) with |du| >= |dv|: which touch no blocked cell
    (``blocked`` padded by one cell each side): :func:`mtusp.visibility._free_many`, the same rule."""
    from mtusp.visibility import _free_many

    return _free_many(blocked, u0, v0, np.asarray(u1, dtype=float), np.asarray(v1, dtype=float))


def padded_blocked(free: np.ndarray) -> np.ndarray:
    """``~free`` with a ring of blocked cells around it (index shift of one)."""
    return np.pad(~np.asarray(free, dtype=bool), 1, constant_values=True)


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
    u0, v0, u1, v1 = p[:, 0], p[:, 1], q[:, 0], q[:, 1]
    out = np.empty(len(u0), dtype=bool)
    xm = np.abs(u1 - u0) >= np.abs(v1 - v0)
    out[xm] = _chords_free_major(blocked, u0[xm], v0[xm], u1[xm], v1[xm])
    ym = ~xm
    out[ym] = _chords_free_major(blocked.T, v0[ym], u0[ym], v1[ym], u1[ym])
    return out


def points_free(blocked: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Which points lie in a free cell (a point on a cell border needs every cell it touches free)."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    return chords_free(blocked, np.repeat(uv, 2, axis=0))[::2] if len(uv) else np.ones(0, dtype=bool)


class Clearance:
    """Distances from points and chords to the blocked squares of one grid (in cells)."""

    def __init__(self, free: np.ndarray, reach_cells: float):
        self.free = np.asarray(free, dtype=bool)
        self.blocked = padded_blocked(self.free)
        self.reach = float(reach_cells)
        self.k = int(np.ceil(self.reach)) + 1

    def _window(self, umin: float, umax: float, vmin: float, vmax: float) -> tuple[np.ndarray, np.ndarray]:
        """Blocked squares (column, row) near a box, as lower-left corners in grid coordinates."""
        k = self.k
        c0, c1 = int(np.floor(umin)) - k, int(np.floor(umax)) + k
        r0, r1 = int(np.floor(vmin)) - k, int(np.floor(vmax)) + k
        h, w = self.free.shape
        c0, c1 = max(c0, -1), min(c1, w)
        r0, r1 = max(r0, -1), min(r1, h)
        if c0 > c1 or r0 > r1:
            return np.zeros(0), np.zeros(0)
        sub = self.blocked[r0 + 1:r1 + 2, c0 + 1:c1 + 2]
        rr, cc = np.nonzero(sub)
        return (cc + c0).astype(float), (rr + r0).astype(float)

    def points(self, uv: np.ndarray) -> np.ndarray:
        """Distance of each point to the nearest blocked square, capped at ``reach`` (+1 cell)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        k = self.k
        offs = np.arange(-k, k + 1)
        dr, dc = (a.ravel() for a in np.meshgrid(offs, offs, indexing="ij"))
        h, w = self.free.shape
        u, v = uv[:, 0:1], uv[:, 1:2]
        c = np.floor(u).astype(np.int64) + dc[None, :]
        r = np.floor(v).astype(np.int64) + dr[None, :]
        # beyond the ring of the padded grid is outside the map: blocked, as the ring is
        blk = self.blocked[np.clip(r, -1, h) + 1, np.clip(c, -1, w) + 1]
        dx = np.maximum(np.maximum(c - u, 0.0), u - (c + 1))
        dy = np.maximum(np.maximum(r - v, 0.0), v - (r + 1))
        d = np.where(blk, np.hypot(dx, dy), np.inf)
        return np.minimum(self.reach + 1.0, d.min(axis=1, initial=np.inf)) if len(uv) else np.zeros(0)

    def chord(self, p: np.ndarray, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(distance, nearest obstacle point, nearest chord point) of the chord p-q; assumes it is free."""
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        cs, rs = self._window(min(p[0], q[0]), max(p[0], q[0]), min(p[1], q[1]), max(p[1], q[1]))
        if len(cs) == 0:
            return self.reach + 1.0, p.copy(), p.copy()
        best = (np.inf, p, p)
        # chord endpoints to squares
        for e in (p, q):
            ox = np.clip(e[0], cs, cs + 1)
            oy = np.clip(e[1], rs, rs + 1)
            d = np.hypot(ox - e[0], oy - e[1])
            i = int(np.argmin(d))
            if d[i] < best[0]:
                best = (float(d[i]), np.array([ox[i], oy[i]]), e.copy())
        # square corners to the chord
        cx = np.concatenate([cs, cs + 1, cs, cs + 1])
        cy = np.concatenate([rs, rs, rs + 1, rs + 1])
        dvec = q - p
        ll = float(dvec @ dvec)
        t = np.zeros(len(cx)) if ll == 0 else np.clip(((cx - p[0]) * dvec[0] + (cy - p[1]) * dvec[1]) / ll, 0, 1)
        mx, my = p[0] + t * dvec[0], p[1] + t * dvec[1]
        d = np.hypot(cx - mx, cy - my)
        i = int(np.argmin(d))
        if d[i] < best[0]:
            best = (float(d[i]), np.array([cx[i], cy[i]]), np.array([mx[i], my[i]]))
        return best
