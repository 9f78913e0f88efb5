"""Where a car-like rover can stop to look: the viewpoint sites of a car, before the search (issue 21).

A skid rover turns in place, so any free cell is a viewpoint it can reach and leave. A car of turning
radius R cannot: in a pocket by a wall, a dead end one aisle wide, it can get in but not turn round.
This module finds, once per map and car, the cells the car can reach *and leave*, so that the views
search (:mod:`mtusp.viewsetup`) only places viewpoints there, and the order it keeps is one the car
drives.

The car's poses are a state lattice: every free cell of the planning grid (the free space of the
robot's centre) with the grid's eight headings. From each pose the car drives a short forward
motion (:func:`_motions`): a step straight on, or a turn of 45 degrees to the left or right on an
arc no tighter than R, each ending exactly on a cell centre; a motion is allowed when every cell its
centre passes is free.
On that directed graph (:func:`scipy.sparse.csgraph.connected_components`, no compiled kernel):

- the *through* poses are the largest strongly connected set of each connected part of the map:
  from any of them the car reaches any other driving forward only. A cell with a through pose is a
  site for every car (it drives through it and on).
- a car that may reverse can also stop where it gets to forward from there and back out the way it
  came (one cusp at the viewpoint, as :mod:`mtusp.car` drives it), or back in and leave forward:
  the poses reachable from the through poses, and those that reach them. Such a site costs a visit
  :func:`CarSites.stop_penalty_m` more (two changes of direction, the turn), which the search's leg
  costs carry.

The lattice errs on the car's side (eight headings, turns on arcs at least R wide), so a site it
finds is one the car can drive to; it may miss a way that needs other headings; the shaping
(:mod:`mtusp.car`) and the plan's check still judge the path actually driven. A map finer than
:data:`MAX_CELLS` free cells is judged on merged cells, a merged cell free only when all its cells are.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from mtusp.area import Area
from mtusp.car import CUSP_COST_M

log = logging.getLogger(__name__)

HEADINGS = 8            # the grid's: a straight step always ends on a cell centre
MAX_CELLS = 70_000      # free cells judged at the grid's own resolution; beyond, on merged cells
TOUCH = 0.05            # cells: how near a motion's centre path may pass a cell without touching it


@dataclass(frozen=True)
class CarSites:
    """The cells (masks of the planning grid) a car can stop at: ``through`` (driving forward only),
    ``sites`` (those, and with a cusp there when it may reverse), for this ``turn_radius_m``."""

    through: np.ndarray
    sites: np.ndarray
    turn_radius_m: float
    can_reverse: bool

    @property
    def stop_penalty_m(self) -> float:
        """The extra metres a visit to a site off the through cells costs: two changes of direction
        and about half a turning circle driven more."""
        return 2.0 * CUSP_COST_M + math.pi * self.turn_radius_m

    def penalties_m(self, cells: np.ndarray) -> np.ndarray:
        """The extra metres a visit to each of ``cells`` ((n, 2) rows, columns) costs (0 on the through cells)."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        return np.where(self.through[cells[:, 0], cells[:, 1]], 0.0, self.stop_penalty_m)


def _base_turn(turn_radius_m: float, cell_m: float) -> tuple[np.ndarray, int, int]:
    """The lattice's turn from heading 0 to 45 degrees (left): an arc of radius at least the car's, then
    straight on at 45 degrees to a cell centre (a, b) cells ahead and to the left; its points (k, 2)
    in cells, sampled every quarter cell, and (a, b)."""
    d = max(1, math.ceil(turn_radius_m / cell_m * math.tan(math.pi / 8) - 1e-9))   # a - b
    rho = d / math.tan(math.pi / 8)                                               # >= R, in cells
    b = max(1, math.ceil(rho * (1 - math.cos(math.pi / 4)) - 1e-9))
    a = b + d
    t = np.linspace(0.0, math.pi / 4, max(2, int(math.ceil(rho * math.pi / 4 / 0.25))) + 1)
    arc = np.stack([rho * np.sin(t), rho * (1 - np.cos(t))], axis=1)
    tail = np.linspace(arc[-1], (a, b), max(2, int(math.ceil(np.hypot(a - arc[-1, 0], b - arc[-1, 1]) / 0.25)) + 1))
    return np.concatenate([arc, tail[1:]]), a, b


def _motions(turn_radius_m: float, cell_m: float) -> list[tuple[np.ndarray, int, int, int, float]]:
    """Every forward motion of the lattice: (cells the centre passes as (k, 2) row/column offsets from
    its cell, end row offset, end column offset, start heading, end heading, metres driven).

    Headings are the eight of the grid (0: east, counter-clockwise in 45 degree steps). A motion is a
    step to the next cell straight on, or a turn by 45 degrees (:func:`_base_turn` and its images
    under the grid's eight symmetries, and those driven the other way round): every motion ends
    exactly on a cell centre and turns no tighter than the car, so the lattice errs on the side of
    the car (a way it finds, the car can drive)."""
    pts, a, b = _base_turn(turn_radius_m, cell_m)
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum()) * cell_m
    shapes = [(pts, 0, 1), (pts[::-1] - pts[-1], 5, 4)]      # 0 -> 45 degrees, and back: 225 -> 180
    out = {}
    for k in range(4):                                          # rotations by 90 degrees ...
        cs, sn = round(math.cos(k * math.pi / 2)), round(math.sin(k * math.pi / 2))
        for mirror in (False, True):                            # ... of the shapes and their mirror images
            for p, h0, h1 in shapes:
                x, y = p[:, 0], (-p[:, 1] if mirror else p[:, 1])
                hs = [(-h) % 8 if mirror else h for h in (h0, h1)]
                xr, yr = cs * x - sn * y, sn * x + cs * y
                hs = [(h + 2 * k) % 8 for h in hs]
                out[(hs[0], hs[1])] = _passed(xr, yr, length)
    for h in range(8):                                          # straight on
        dx, dy = round(math.cos(h * math.pi / 4) * 1.0000001), round(math.sin(h * math.pi / 4) * 1.0000001)
        s = np.linspace(0.0, 1.0, 9)
        out[(h, h)] = _passed(s * dx, s * dy, math.hypot(dx, dy) * cell_m)
    return [(passed, er, ec, h0, h1, m) for (h0, h1), (passed, er, ec, m) in sorted(out.items())]


def _passed(x: np.ndarray, y: np.ndarray, length_m: float) -> tuple[np.ndarray, int, int, float]:
    """The cells (row, column offsets) within :data:`TOUCH` cells of points (x, y) (in cells from a cell
    centre: a diagonal step touches the two cells beside it, as the grid's no corner cutting), the
    end's offsets, and the length."""
    cells = [np.stack([-np.floor(y + 0.5 + ey), np.floor(x + 0.5 + ex)], axis=1)
             for ex in (-TOUCH, TOUCH) for ey in (-TOUCH, TOUCH)]
    end_r, end_c = -int(np.floor(y[-1] + 0.5)), int(np.floor(x[-1] + 0.5))
    return np.unique(np.concatenate(cells).astype(np.int64), axis=0), end_r, end_c, length_m


def _merged(free: np.ndarray) -> tuple[np.ndarray, int]:
    """``free`` on merged cells (a merged cell free when all its cells are) when it has more than
    MAX_CELLS free cells, and the factor (1: as given)."""
    f = max(1, int(math.ceil(math.sqrt(free.sum() / MAX_CELLS))))
    if f == 1:
        return free, 1
    h, w = free.shape
    padded = np.zeros((-(-h // f) * f, -(-w // f) * f), dtype=bool)
    padded[:h, :w] = free
    return padded.reshape(padded.shape[0] // f, f, padded.shape[1] // f, f).all(axis=(1, 3)), f


def _graph(free: np.ndarray, motions, cell_index: np.ndarray):
    """The forward motions between poses (node = free cell index * HEADINGS + heading) as a sparse matrix
    of the metres each drives."""
    from scipy import sparse

    h, w = free.shape
    pad = max(int(np.abs(p).max()) for p, *_ in motions) + 2
    big = np.zeros((h + 2 * pad, w + 2 * pad), dtype=bool)
    big[pad:pad + h, pad:pad + w] = free
    rr, cc = np.nonzero(free)
    src, dst, metres = [], [], []
    for passed, er, ec, h0, h1, length_m in motions:
        ok = np.ones(len(rr), dtype=bool)
        for dr, dc in passed:
            ok &= big[rr + dr + pad, cc + dc + pad]
        i = np.flatnonzero(ok)
        src.append(cell_index[rr[i], cc[i]] * HEADINGS + h0)
        dst.append(cell_index[rr[i] + er, cc[i] + ec] * HEADINGS + h1)
        metres.append(np.full(len(i), length_m))
    src, dst = np.concatenate(src), np.concatenate(dst)
    n = len(rr) * HEADINGS
    return sparse.csr_matrix((np.concatenate(metres), (src, dst)), shape=(n, n))


def _reached(graph, start: np.ndarray) -> np.ndarray:
    """Poses reachable along ``graph`` from any of the ``start`` poses (bool)."""
    from scipy import sparse
    from scipy.sparse import csgraph

    n = graph.shape[0]
    hub = sparse.csr_matrix((np.ones(int(start.sum())), (np.full(int(start.sum()), n),
                             np.flatnonzero(start))), shape=(n + 1, n + 1))
    g = sparse.bmat([[graph, None], [None, sparse.csr_matrix((1, 1))]], format="csr") + hub
    order = csgraph.breadth_first_order(g, n, directed=True, return_predecessors=False)
    out = np.zeros(n + 1, dtype=bool)
    out[order] = True
    return out[:n]


def _through(graph) -> np.ndarray:
    """The poses of the largest strongly connected set of each weakly connected part (bool)."""
    from scipy.sparse import csgraph

    _, weak = csgraph.connected_components(graph, directed=True, connection="weak")
    _, strong = csgraph.connected_components(graph, directed=True, connection="strong")
    size = np.bincount(strong)
    best = {}
    for part, comp in zip(weak, strong):   # the largest strong set within each weak part
        if part not in best or size[comp] > size[best[part]]:
            best[part] = comp
    keep = np.zeros(len(size), dtype=bool)
    keep[[c for c in best.values() if size[c] > 1]] = True
    return keep[strong]


@dataclass(frozen=True)
class PoseLattice:
    """The car's poses and forward motions on ``free`` (the planning grid's reach, merged ``factor``
    times): ``index`` of each free cell, ``graph`` (pose -> pose, metres)."""

    free: np.ndarray
    factor: int
    index: np.ndarray
    graph: object

    @staticmethod
    def build(area: Area, reach: np.ndarray, turn_radius_m: float) -> "PoseLattice":
        free, f = _merged(area.free & reach)
        index = np.full(free.shape, -1, dtype=np.int64)
        index[free] = np.arange(int(free.sum()))
        return PoseLattice(free, f, index, _graph(free, _motions(float(turn_radius_m), area.resolution * f), index))


def car_sites(area: Area, reach: np.ndarray, turn_radius_m: float, can_reverse: bool) -> CarSites:
    """The :class:`CarSites` of a car with this turning radius on the ``reach`` cells of ``area``."""
    free0 = area.free & reach
    lat = PoseLattice.build(area, reach, turn_radius_m)
    free, f, graph = lat.free, lat.factor, lat.graph
    cell_m = area.resolution * f
    core = _through(graph)
    ok = core | (_reached(graph, core) | _reached(graph.T.tocsr(), core) if can_reverse else core)
    rr, cc = np.nonzero(free)
    through = np.zeros(free.shape, dtype=bool)
    sites = np.zeros(free.shape, dtype=bool)
    through[rr, cc] = core.reshape(-1, HEADINGS).any(axis=1)
    sites[rr, cc] = ok.reshape(-1, HEADINGS).any(axis=1)
    if f > 1:   # back onto the planning grid's cells
        h, w = free0.shape
        through = np.kron(through, np.ones((f, f), dtype=bool))[:h, :w] & free0
        sites = np.kron(sites, np.ones((f, f), dtype=bool))[:h, :w] & free0
    log.info("car sites (turning radius %.2f m%s, %d headings on %g m cells): %d of %d cells, %d of them "
             "driven through forward", turn_radius_m, "" if can_reverse else ", forward only", HEADINGS, cell_m,
             int(sites.sum()), int(free0.sum()), int(through.sum()))
    return CarSites(through=through, sites=sites, turn_radius_m=float(turn_radius_m), can_reverse=bool(can_reverse))


def sites_for(area: Area, reach: np.ndarray, vehicle) -> CarSites | None:
    """The sites of ``vehicle`` (a :class:`~mtusp.vehicle.VehicleModel`) when it is a car, else None."""
    from mtusp.variants import Steering

    if vehicle.steering != Steering.CAR:
        return None
    return car_sites(area, reach, float(vehicle.turn_radius_m), bool(vehicle.can_reverse))
