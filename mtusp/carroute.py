"""A car's way between two viewpoints where the taut polyline's way is not drivable (issue 21).

The taut polyline between two viewpoints is the skid rover's shortest way: through a gap one cell
wide, round a corner the car cannot take. Where the car's shaping (:mod:`mtusp.car`) leaves such a
leg undrivable, the stretch between the viewpoints either side is routed again on the car's pose
lattice (:class:`mtusp.carsites.PoseLattice`): the shortest way in metres driven, forward, and
backwards at :data:`mtusp.car.REVERSE_FACTOR` with a change of direction costing
:data:`mtusp.car.CUSP_COST_M` where the car may reverse (Dijkstra over poses x direction,
:func:`scipy.sparse.csgraph.dijkstra`). Its cells' centres become the stretch's key points, so the
shaping runs along a way the car can drive, and where the lattice turned round the car may stop
and reverse there. The stretch is shaped alone and kept where it has fewer undrivable legs.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from mtusp.area import Area
from mtusp.car import CUSP_COST_M, REVERSE_FACTOR
from mtusp.carsites import HEADINGS, PoseLattice

log = logging.getLogger(__name__)


def lattice_way(lat: PoseLattice, area: Area, a_xy, b_xy, can_reverse: bool) -> np.ndarray | None:
    """Map-frame centres (n, 2) of the lattice cells the car drives through from ``a_xy`` to ``b_xy``
    (both excluded), None where the lattice has no way."""
    from scipy import sparse
    from scipy.sparse import csgraph

    f = lat.factor
    ra, ca = area.cell_of(*a_xy)
    rb, cb = area.cell_of(*b_xy)
    ia, ib = lat.index[ra // f, ca // f], lat.index[rb // f, cb // f]
    if ia < 0 or ib < 0:
        return None
    g = lat.graph
    n = g.shape[0]
    if can_reverse:   # layer 0 forward, layer 1 backward (a motion driven in reverse), cusps between
        eye = sparse.identity(n, format="csr") * CUSP_COST_M
        g = sparse.bmat([[g, eye], [eye, g.T * REVERSE_FACTOR]], format="csr")
    sources = ia * HEADINGS + np.arange(HEADINGS)
    if can_reverse:
        sources = np.concatenate([sources, sources + n])
    dist, pred, _ = csgraph.dijkstra(g, indices=sources, min_only=True, return_predecessors=True)
    targets = ib * HEADINGS + np.arange(HEADINGS)
    if can_reverse:
        targets = np.concatenate([targets, targets + n])
    best = int(targets[np.argmin(dist[targets])])
    if not np.isfinite(dist[best]):
        return None
    poses = [best]
    while pred[poses[-1]] >= 0:
        poses.append(int(pred[poses[-1]]))
    rr, cc = np.nonzero(lat.free)
    half = 0.5 * (f - 1) * area.resolution      # a merged cell's centre from its first cell's
    pts = []
    for p in reversed(poses):
        i = (p % n) // HEADINGS
        x, y = area.cell_center(int(rr[i]) * f, int(cc[i]) * f)
        pt = (float(x) + half, float(y) - half)
        if not pts or pt != pts[-1]:
            pts.append(pt)
    return np.asarray(pts[1:-1], dtype=float).reshape(-1, 2)


def reroute_legs(area: Area, waypoints: np.ndarray, surveillance: tuple[int, ...], vehicle, shaped, shape,
                 lattice: PoseLattice, deadline: float | None = None):
    """The polyline with the stretches (viewpoint to viewpoint) around each undrivable leg of ``shaped``
    routed on the ``lattice``: the leg's stretch and the one either side (the car's heading at a
    viewpoint joins them), kept where that window shapes with fewer undrivable legs. Returns
    (waypoints, surveillance, shaped), the input where nothing helps. ``shape(waypoints,
    surveillance)`` shapes a polyline; nothing new is begun after ``deadline`` (``time.monotonic()``)."""
    wps, marks = np.asarray(waypoints, dtype=float), tuple(surveillance)
    bounds = sorted({0, *marks, len(wps) - 1})
    driven_bounds = sorted({0, *shaped.surveillance, len(shaped.waypoints) - 1})
    if len(bounds) != len(driven_bounds):
        return wps, marks, shaped
    bad = sorted({int(np.searchsorted(driven_bounds, a, side="right")) - 1 for a, _ in shaped.undrivable})
    changed, free_below = 0, len(bounds)
    for k in reversed(bad):   # from the end, so that the earlier stretches' indices hold
        if deadline is not None and time.monotonic() > deadline:
            log.info("no time left to route the car's undrivable legs on its lattice")
            break
        k0, k1 = max(0, k - 1), min(len(bounds) - 1, k + 2)
        if k1 > free_below:
            continue
        lo, hi = bounds[k0], bounds[k1]
        pts, ends = [wps[lo]], [0]
        for j in range(k0, k1):
            way = lattice_way(lattice, area, wps[bounds[j]], wps[bounds[j + 1]], bool(vehicle.can_reverse))
            pts.extend(wps[bounds[j] + 1:bounds[j + 1]] if way is None else way)
            pts.append(wps[bounds[j + 1]])
            ends.append(len(pts) - 1)
        window = np.asarray(pts, dtype=float)
        inside = [m for m in marks if lo <= m <= hi]
        before = shape(wps[lo:hi + 1], tuple(m - lo for m in inside))
        after = shape(window, tuple(ends[bounds.index(m) - k0] for m in inside))
        if len(after.undrivable) >= len(before.undrivable):
            continue
        shift = len(window) - (hi - lo + 1)
        marks = tuple(m if m < lo else (lo + ends[bounds.index(m) - k0] if m <= hi else m + shift) for m in marks)
        wps = np.concatenate([wps[:lo], window, wps[hi + 1:]])
        changed, free_below = changed + 1, k0
    if not changed:
        return np.asarray(waypoints, dtype=float), tuple(surveillance), shaped
    again = shape(wps, marks)
    log.info("%d stretches routed on the car's lattice: %d undrivable legs before, %d after", changed,
             len(shaped.undrivable), len(again.undrivable))
    if len(again.undrivable) < len(shaped.undrivable):
        return wps, marks, again
    return np.asarray(waypoints, dtype=float), tuple(surveillance), shaped
