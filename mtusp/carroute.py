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
from mtusp.taut import dedupe

log = logging.getLogger(__name__)


def lattice_way(lat: PoseLattice, area: Area, a_xy, b_xy, can_reverse: bool) -> np.ndarray | None:
    """Map-frame centres (n, 2) of the lattice cells the car drives through from ``a_xy`` to ``b_xy``
    (both excluded), None where the lattice has no way."""
    ways = lattice_ways(lat, area, [a_xy, b_xy], can_reverse)
    return None if ways is None else ways[0]


def lattice_ways(lat: PoseLattice, area: Area, points, can_reverse: bool) -> list[np.ndarray] | None:
    """The car's one way through ``points`` in order (map frame): for each consecutive pair the centres
    (n, 2) of the lattice cells between them (both excluded). The car keeps its pose from one stretch
    to the next (a forward car cannot turn round on a viewpoint). None where the lattice has no way.

    One Dijkstra over a layer of the lattice per stretch (pose x direction where the car may reverse),
    a layer joined to the next at the poses of the point between them."""
    from scipy import sparse
    from scipy.sparse import csgraph

    f = lat.factor
    cells = [lat.index[r // f, c // f] for r, c in (area.cell_of(*p) for p in points)]
    if min(cells) < 0:
        return None
    g, n = lat.graph, lat.graph.shape[0]
    if can_reverse:   # forward poses, then backward ones (a motion driven in reverse), cusps between
        eye = sparse.identity(n, format="csr") * CUSP_COST_M
        g = sparse.bmat([[g, eye], [eye, g.T * REVERSE_FACTOR]], format="csr")
    size, layers = g.shape[0], len(points) - 1

    def poses(k):   # the poses (in a layer) at points[k]
        p = cells[k] * HEADINGS + np.arange(HEADINGS)
        return np.concatenate([p, p + n]) if can_reverse else p

    joins = [np.stack([(k - 1) * size + poses(k), k * size + poses(k)]) for k in range(1, layers)]
    join = np.concatenate(joins, axis=1) if joins else np.zeros((2, 0), dtype=np.int64)
    big = sparse.block_diag([g] * layers, format="csr") + sparse.csr_matrix(
        (np.full(join.shape[1], 1e-9), (join[0], join[1])), shape=(size * layers, size * layers))
    dist, pred, _ = csgraph.dijkstra(big, indices=poses(0), min_only=True, return_predecessors=True)
    targets = (layers - 1) * size + poses(layers)
    best = int(targets[np.argmin(dist[targets])])
    if not np.isfinite(dist[best]):
        return None
    chain = [best]
    while pred[chain[-1]] >= 0:
        chain.append(int(pred[chain[-1]]))
    rr, cc = np.nonzero(lat.free)
    half = 0.5 * (f - 1) * area.resolution      # a merged cell's centre from its first cell's
    ways: list[list] = [[] for _ in range(layers)]
    for node in reversed(chain):
        layer, i = node // size, (node % size % n) // HEADINGS
        x, y = area.cell_center(int(rr[i]) * f, int(cc[i]) * f)
        pt = (float(x) + half, float(y) - half)
        if not ways[layer] or pt != ways[layer][-1]:
            ways[layer].append(pt)
    return [np.asarray(w[1:-1], dtype=float).reshape(-1, 2) for w in ways]


def _without_repeats(pts: np.ndarray, ends: list[int]) -> tuple[np.ndarray, list[int]]:
    """``pts`` without a point equal to the one before it (a lattice way may pass its end's cell on the
    way), and ``ends`` (indices into ``pts``) moved along."""
    kept, new = dedupe(pts)
    return kept, [int(new[e]) for e in ends]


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
        ways = lattice_ways(lattice, area, [wps[b] for b in bounds[k0:k1 + 1]], bool(vehicle.can_reverse))
        if ways is None:
            continue
        pts, ends = [wps[lo]], [0]
        for j, way in zip(range(k0, k1), ways):
            pts.extend(way)
            pts.append(wps[bounds[j + 1]])
            ends.append(len(pts) - 1)
        window, ends = _without_repeats(np.asarray(pts, dtype=float), ends)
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
