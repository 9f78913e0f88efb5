"""Skid steering: straight legs, turns in place, and a clearance margin where there is room.

The taut polyline hugs obstacle corners (a leg may pass a hair from a blocked
cell). Each leg is pushed off the obstacle it comes closest to: a new vertex is put
at ``clearance`` from that obstacle point, on the leg's side, and both new legs are
treated the same way, as long as the nearest approach grows and every new leg stays
free by the grid rule. Non-surveillance vertices closer than ``clearance`` to an
obstacle are first moved straight away from it. Surveillance points, the start and
the end are never moved, so the plan's coverage is unchanged. Where a passage is
narrower than twice the clearance the leg keeps what room there is (it is never
made worse, and never leaves free space). Last, the path is pulled taut again in
the clearance it has: a vertex is dropped when the leg that replaces it is free and
keeps as much clearance as the legs it replaces (or the full clearance).
"""

from __future__ import annotations

import numpy as np

from mtusp.area import Area
from mtusp.swept import Clearance, chords_free, pairs_free

_MAX_DEPTH = 6
_LOOK = 24
_OVERSHOOT = 1.3     # new vertices go a little beyond the clearance, so that joining legs later keeps it


def _to_uv(area: Area, xy: np.ndarray) -> np.ndarray:
    u, v = area.to_grid(xy[:, 0], xy[:, 1])
    return np.stack([u, v], axis=1)


def _to_xy(area: Area, uv: np.ndarray) -> np.ndarray:
    x = area.origin[0] + uv[:, 0] * area.resolution
    y = area.origin[1] + (area.height - uv[:, 1]) * area.resolution
    return np.stack([x, y], axis=1)


def _push_vertices(cl: Clearance, uv: np.ndarray, fixed: np.ndarray, c: float) -> np.ndarray:
    """Move each free-to-move vertex closer than ``c`` to an obstacle straight away from it, if that stays free."""
    uv = uv.copy()
    d = cl.points(uv)
    for i in np.flatnonzero((d < c) & ~fixed):
        dist, q, m = cl.chord(uv[i], uv[i])
        away = uv[i] - q
        norm = float(np.hypot(*away))
        if norm < 1e-12:
            continue
        for frac in (1.0, 0.75, 0.5):
            cand = q + away / norm * (dist + frac * (c - dist))
            trial = np.array([uv[i - 1], cand, uv[i + 1]])
            if cl.points(cand[None])[0] > dist and chords_free(cl.blocked, trial).all() \
                    and min(cl.chord(trial[0], trial[1])[0], cl.chord(trial[1], trial[2])[0]) >= \
                    min(cl.chord(uv[i - 1], uv[i])[0], cl.chord(uv[i], uv[i + 1])[0]) - 1e-12:
                uv[i] = cand
                break
    return uv


def _clear_leg(cl: Clearance, p: np.ndarray, q: np.ndarray, c: float, depth: int) -> list[np.ndarray]:
    """Vertices after ``p`` (ending with ``q``) so the leg keeps ``c`` from obstacles where it can."""
    dist, obst, near = cl.chord(p, q)
    need = min(c, cl.points(np.array([p, q])).min())
    if dist >= need - 1e-9 or depth == 0:
        return [q]
    away = near - obst
    norm = float(np.hypot(*away))
    if norm < 1e-12:
        return [q]
    for frac in (1.0, 0.6):
        mid = obst + away / norm * (dist + frac * (_OVERSHOOT * c - dist) + 1e-6)
        trial = np.array([p, mid, q])
        if not chords_free(cl.blocked, trial).all():
            continue
        if min(cl.chord(p, mid)[0], cl.chord(mid, q)[0]) <= dist + 1e-9:
            continue
        return _clear_leg(cl, p, mid, c, depth - 1) + _clear_leg(cl, mid, q, c, depth - 1)
    return [q]


def _pull(cl: Clearance, uv: np.ndarray, fixed: np.ndarray, c: float, look: int = _LOOK) -> np.ndarray:
    """Indices of the vertices kept when legs are joined wherever the joined leg loses no clearance.

    From each kept vertex, the farthest later vertex (not past a fixed one, at most
    ``look`` ahead) whose straight leg is free and keeps as much clearance as the legs
    it replaces (or ``c``) is kept next.
    """
    n = len(uv)
    legs = np.array([cl.chord(uv[i], uv[i + 1])[0] for i in range(n - 1)])
    keep = [0]
    k = 0
    while k < n - 1:
        stop = k + 1
        while stop < min(n - 1, k + look) and not fixed[stop]:
            stop += 1
        nxt = k + 1
        if stop > k + 1:
            js = np.arange(k + 2, stop + 1)
            free = pairs_free(cl.blocked, np.repeat(uv[k][None, :], len(js), axis=0), uv[js])
            for j in js[::-1]:
                if free[j - k - 2] and cl.chord(uv[k], uv[j])[0] >= min(c, legs[k:j].min()) - 1e-9:
                    nxt = int(j)
                    break
        keep.append(nxt)
        k = nxt
    return np.array(keep)


def clear_path(area: Area, waypoints: np.ndarray, surveillance: tuple[int, ...], clearance_m: float, *,
               split_legs: bool = True) -> tuple[np.ndarray, tuple[int, ...]]:
    """The skid path: ``waypoints`` with legs kept ``clearance_m`` off obstacles where there is room.

    Returns the new waypoints and the new index of each surveillance point (same
    points, same order). With ``clearance_m`` 0 the path comes back unchanged.
    """
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if clearance_m <= 0 or len(wps) < 2:
        return wps.copy(), tuple(surveillance)
    c = clearance_m / area.resolution
    cl = Clearance(area.free, c)
    uv = _to_uv(area, wps)
    fixed = np.zeros(len(uv), dtype=bool)
    fixed[[0, len(uv) - 1]] = True
    fixed[list(surveillance)] = True
    uv = _push_vertices(cl, uv, fixed, c)
    out = [uv[0]]
    new_index = [0]
    for k in range(len(uv) - 1):
        out.extend(_clear_leg(cl, uv[k], uv[k + 1], c, _MAX_DEPTH if split_legs else 0))
        new_index.append(len(out) - 1)
    xy = _to_xy(area, np.array(out))
    # Original vertices come back exactly (no round trip through grid coordinates).
    xy[new_index] = np.where(fixed[:, None], wps, xy[new_index])
    if not split_legs:
        return xy, tuple(new_index[i] for i in surveillance)
    is_fixed = np.zeros(len(out), dtype=bool)
    is_fixed[[new_index[i] for i in np.flatnonzero(fixed)]] = True
    kept = _pull(cl, np.array(out), is_fixed, c)
    where = {int(old): new for new, old in enumerate(kept)}
    return xy[kept], tuple(where[new_index[i]] for i in surveillance)
