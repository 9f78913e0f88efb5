"""Set-up of the default method: viewpoint candidates, their views and distances, once per map.

A :class:`ViewInstance` holds what does not depend on where the vehicles are
or what is still unseen: the reachable targets, the view table of the lattice
candidates (:mod:`mtusp.viewpoints`) and the distances between candidates.
:func:`problem` adds the vehicles (their depot rows, exact, one Dijkstra
each) and what is left to see, in milliseconds, so a replan reuses the
instance of the first plan (``plan(..., reuse=instance)``).

The set-up is bounded by time: finer lattice levels are viewed only while
the projected cost (view and distances per candidate) fits the share of the
budget given to it, and a map too large for the budget is planned on
coarser cells (:func:`coarse_factor`).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from mtusp.area import Area
from mtusp.carsites import CarSites
from mtusp.errors import PlanInputError
from mtusp.distances import _rows, _spread
from mtusp.grid import GridGraph, build_graph
from mtusp.variants import Steering
from mtusp.viewpoints import ViewTable, build_views
from mtusp.viewstate import ViewProblem
from mtusp.visibility import visible_from

log = logging.getLogger(__name__)

EXACT_LIMIT = 6e6  # candidate x free-cell products below which every distance is exact
HUBS = 48
APART = 1e9  # metres between points no path joins: never worth a move
NEAR = 40  # replacements tried for a viewpoint: its nearest candidates
CELLS_PER_SECOND = 40_000  # cells a second of budget can set up (Berlin_1_256, 47 000 cells: ~1.5 s at least)
MIN_AFFORDABLE = 60_000  # never coarser below this many cells: planning on coarse cells loses the cells at walls


@dataclass(frozen=True, kw_only=True)
class ViewInstance:
    """What the first plan computed and a replan reuses (map, targets, candidates, views, distances)."""

    area: Area
    reach: np.ndarray  # reachable free cells (the targets when nothing is seen yet)
    graph: GridGraph
    table: ViewTable
    nodes: np.ndarray  # graph node of each candidate
    dist: np.ndarray  # (K, K) float32 metres, exact within ``local_limit_m``, else an upper bound via hubs
    hub_nodes: np.ndarray  # graph nodes of the hubs
    hub_dist: np.ndarray  # (K, H) exact distances candidate -> hub
    sensor_range_m: float
    source: Area  # the map as the caller gave it (``area`` may be coarser)
    local_limit_m: float
    near: np.ndarray  # (K, M) each candidate's nearest candidates
    setup_s: float
    hubs: int = HUBS  # hubs asked for (a replay asks for as many)
    car: CarSites | None = None  # a car's sites: where its candidates are, what a visit costs (mtusp.carsites)
    legs: dict = field(default_factory=dict, compare=False, repr=False)
    """Taut legs between graph nodes, (a, b) -> waypoints after a's cell centre, filled as plans are
    built (:func:`mtusp.taut.build_polyline`): a replan's legs are mostly the first plan's."""

    @property
    def view_limit(self) -> int | None:
        """Candidates viewed before the deadline stopped the lattice (None: every level was viewed)."""
        return None if self.table.complete else int(sum(self.table.levels[:-1]))

    def fits(self, area: Area, starts_xy, sensor_range_m: float, vehicle=None) -> bool:
        """Whether this instance can serve a plan on ``area`` (the map as given, before any
        coarsening) from these map-frame start points, for ``vehicle`` (a
        :class:`~mtusp.vehicle.VehicleModel`; None: the one it was made for)."""
        src = self.source
        if not ((vehicle is None or _made_for(self.car, vehicle)) and area.shape == src.shape and area.resolution == src.resolution and area.origin == src.origin
                and sensor_range_m == self.sensor_range_m
                and (area.free is src.free or bool(np.array_equal(area.free, src.free)))):
            return False
        for x, y in starts_xy:
            try:
                r, c = self.area.cell_of(float(x), float(y))
            except ValueError:
                return False
            if not self.reach[r, c]:
                return False
        return True


def _made_for(car: CarSites | None, vehicle) -> bool:
    """Whether an instance with these car sites (None: none, a skid rover's) serves ``vehicle``."""
    if car is None or vehicle.steering != Steering.CAR:
        return car is None and vehicle.steering != Steering.CAR
    return (car.turn_radius_m, car.can_reverse) == (float(vehicle.turn_radius_m), bool(vehicle.can_reverse))


def coarse_factor(targets: int, time_limit_s: float | None) -> int:
    """1, or the factor by which cells are merged so that the set-up fits the budget."""
    if time_limit_s is None or not math.isfinite(time_limit_s):
        return 1
    affordable = max(CELLS_PER_SECOND * time_limit_s, MIN_AFFORDABLE)
    if targets <= affordable:
        return 1
    return int(math.ceil(math.sqrt(targets / affordable)))


def _dijkstra_seconds(graph: GridGraph, limit: float, probes: int = 16) -> float:
    """Seconds per source of the bounded Dijkstra rows on this graph: timed from ``probes`` nodes spread
    over it, as the rows are computed (threads and all), after a call that loads the compiled search
    (whose allocations would otherwise count as a source's cost)."""
    none = np.zeros(0, dtype=np.int64)
    nodes = np.unique(np.linspace(0, graph.n - 1, probes).astype(np.int64))
    _rows(graph, nodes[:1], none, limit)
    t = time.monotonic()
    _rows(graph, nodes, none, limit)
    return (time.monotonic() - t) / len(nodes)


def coarse_mask(mask: np.ndarray, fine: Area, coarse: Area) -> np.ndarray:
    """A mask of ``fine``'s cells on ``coarse``'s cells: a coarse cell is set when any of its fine cells is."""
    f = int(round(coarse.resolution / fine.resolution))
    hh, ww = coarse.shape
    padded = np.zeros((hh * f, ww * f), dtype=bool)
    padded[:mask.shape[0], :mask.shape[1]] = mask
    return padded.reshape(hh, f, ww, f).any(axis=(1, 3))


def prepare_views(area: Area, reach: np.ndarray, sensor_range_m: float, *, deadline: float | None,
                  extra: np.ndarray | None = None, source: Area | None = None, hubs: int = HUBS,
                  view_limit: int | None = None, car: CarSites | None = None) -> ViewInstance:
    """Candidates, views (until ``deadline``, coarse levels always; at most ``view_limit`` lattice
    candidates when given) and candidate distances; for a car only at its ``car`` sites."""
    hubs_asked = hubs
    t0 = time.monotonic()
    graph = build_graph(area.free & reach, area.resolution)
    if math.isfinite(sensor_range_m):
        limit = 2.0 * sensor_range_m
    else:
        limit = 50.0 * area.resolution
    est_k = max(1, int(reach.sum()))  # upper bound on candidates, for the exactness test
    exact = est_k * graph.n <= EXACT_LIMIT
    per_cand = 0.0 if exact else _dijkstra_seconds(graph, limit)
    # fewer candidates than EXACT_LIMIT / cells get whole rows (below), which cost more than bounded ones:
    # budgeted as such, or a loaded machine's set-up overruns its deadline by those rows; not probed where
    # that is under 200 candidates (a large map's coarse levels have more; Berlin_1_256's probe: 70 ms)
    exact_below = 0 if exact else int(EXACT_LIMIT // max(graph.n, 1))
    exact_below = exact_below if exact_below >= 200 else 0
    full = _dijkstra_seconds(graph, math.inf, probes=4) if exact_below else 0.0
    t1 = time.monotonic()
    table = build_views(area, reach, sensor_range_m, deadline=deadline, extra=extra, extra_cost_s=per_cand,
                        exact_rows=(exact_below, full), view_limit=view_limit,
                        sites=None if car is None else car.sites)
    t2 = time.monotonic()
    k = table.n
    if car is not None:
        _say_off_sites(area, table, car)
    nodes = graph.index[table.cells[:, 0], table.cells[:, 1]]
    if k * graph.n <= EXACT_LIMIT:
        limit = math.inf
    dist = _rows(graph, nodes, nodes, limit)
    dist = np.minimum(dist, dist.T)
    np.fill_diagonal(dist, 0.0)
    if math.isfinite(limit):
        hubs, hub_dist = _through_hubs(graph, nodes, table.cells, dist, hubs)
        dist = np.minimum(dist, dist.T)
    else:
        hubs = np.zeros(0, dtype=np.int64)
        hub_dist = np.zeros((k, 0), dtype=np.float32)
    log.info("set-up: graph %.2f s, %d views %.2f s, distances %.2f s (limit %g m)", t1 - t0, k, t2 - t1,
             time.monotonic() - t2, limit)
    dist[np.isinf(dist)] = APART  # candidates of different components (one vehicle each)
    return ViewInstance(area=area, reach=reach, graph=graph, table=table, nodes=nodes, dist=dist,
                        hub_nodes=hubs, hub_dist=hub_dist, sensor_range_m=float(sensor_range_m),
                        source=area if source is None else source,
                        local_limit_m=float(limit), near=_nearest(dist, k), setup_s=time.monotonic() - t0,
                        hubs=hubs_asked, car=car)


def _say_off_sites(area: Area, table: ViewTable, car: CarSites) -> None:
    """Log the candidates off the car's sites, there for the cells no place the car can reach and leave sees."""
    off = table.cells[~car.sites[table.cells[:, 0], table.cells[:, 1]]]
    if len(off):
        xs, ys = area.cell_center(off[:, 0], off[:, 1])
        log.warning("%d viewpoint candidates are off the places a car with turning radius %g m can reach and "
                    "leave%s (first at (%.2f, %.2f)): they see cells no such place sees, and the shaping may not "
                    "drive to them", len(off), car.turn_radius_m, "" if car.can_reverse else " driving forward",
                    xs[0], ys[0])


def _through_hubs(graph: GridGraph, nodes: np.ndarray, cells: np.ndarray, dist: np.ndarray,
                  hubs: int) -> tuple[np.ndarray, np.ndarray]:
    """``hubs`` hubs spread over the candidates (their graph nodes, and the exact distances candidate ->
    hub); the pairs of ``dist`` beyond the bounded rows (inf) get an upper bound through the best hub, in place."""
    hub_nodes = nodes[_spread(cells, hubs)]
    hub_dist = _rows(graph, hub_nodes, nodes, math.inf).T.copy()
    for lo in range(0, len(nodes), 64):  # far pairs: an upper bound through the best hub
        blk = dist[lo:lo + 64]
        far = np.isinf(blk)
        if far.any():
            est = (hub_dist[lo:lo + 64, None, :] + hub_dist[None, :, :]).min(axis=2)
            blk[far] = est[far]
    return hub_nodes, hub_dist


def _nearest(dist: np.ndarray, k: int) -> np.ndarray:
    """Each of the ``k`` candidates' NEAR nearest others, nearest first."""
    m = min(NEAR, k - 1)
    if m <= 0:
        return np.zeros((k, 0), dtype=np.int64)
    d = dist.copy()
    np.fill_diagonal(d, np.inf)
    near = np.argpartition(d, m - 1, axis=1)[:, :m]
    return np.take_along_axis(near, np.take_along_axis(d, near, axis=1).argsort(axis=1), axis=1)


@dataclass(frozen=True)
class PathOracle:
    """What :func:`mtusp.taut.build_polyline` reads: the graph, each node's graph index, distance hints."""

    graph: GridGraph
    nodes: np.ndarray
    D: np.ndarray


def problem(vi: ViewInstance, start_cells: list[tuple[int, int]], starts_xy, *, targets: np.ndarray,
            alpha: float, finish_at_start: bool,
            head_starts_m: tuple[float, ...] | None = None) -> tuple[ViewProblem, PathOracle]:
    """The search problem for these starts and these targets (a subset of the instance's reach);
    ``head_starts_m`` (per vehicle) are added to each route's length as the search sees it
    (:func:`with_head_starts`), not to the paths."""
    k, n = vi.table.n, len(start_cells)
    depot_nodes = np.array([vi.graph.index[r, c] for r, c in start_cells], dtype=np.int64)
    all_nodes = np.concatenate([vi.nodes, depot_nodes])
    rows = _rows(vi.graph, depot_nodes, all_nodes, math.inf, np.float64)  # exact rows, as the search costs them
    D = np.zeros((k + n + 1, k + n + 1), dtype=np.float64)
    D[:k, :k] = vi.dist
    D[k:k + n, :k + n] = np.where(np.isinf(rows), APART, rows)
    D[:k + n, k:k + n] = D[k:k + n, :k + n].T
    if vi.car is not None:   # a car's visit to a site it must back out of costs its manoeuvre: half on each leg
        half = 0.5 * vi.car.penalties_m(vi.table.cells)
        D[:k + n, :k] += half[None, :]
        D[:k, :k + n] += half[:, None]
        D[np.arange(k), np.arange(k)] = 0.0
    # the free end (node k + n) is at distance 0 from everything: row and column stay 0
    tid = vi.table.target_id
    fixed = np.zeros(len(vi.table.target_cells), dtype=np.int32)
    done = np.ones(len(fixed), dtype=bool)
    tc = vi.table.target_cells
    done[targets[tc[:, 0], tc[:, 1]]] = False
    fixed[done] = 1  # cells not asked for count as seen
    for xy in starts_xy:
        seen = tid[visible_from(vi.area, xy, vi.sensor_range_m, vi.reach)]
        fixed[seen[seen >= 0]] += 1
    stop_cost = vi.sensor_range_m if math.isfinite(vi.sensor_range_m) else 10.0 * vi.area.resolution
    prob = ViewProblem(D=with_head_starts(D, k, head_starts_m, finish_at_start), table=vi.table, n_vehicles=n,
                       finish_at_start=finish_at_start, fixed_count=fixed, alpha=alpha, stop_cost_m=stop_cost,
                       near=vi.near)
    return prob, PathOracle(vi.graph, all_nodes, D[:k + n, :k + n])


def with_head_starts(D: np.ndarray, k: int, head_starts_m: tuple[float, ...] | None,
                     finish_at_start: bool) -> np.ndarray:
    """``D`` with vehicle v's head start added to every edge at its start node (row and column
    ``k + v``, so ``D`` stays symmetric, as the moves read it): a route has exactly one edge at its
    start (two when it finishes there, each then given half), so every route of v is its head start
    longer whatever it visits; the search balances routes plus head starts. A copy; ``D`` itself
    unchanged (the paths' distance hints read it)."""
    if head_starts_m is None or not any(head_starts_m):
        return D
    n = D.shape[0] - k - 1
    if len(head_starts_m) != n:
        raise PlanInputError(f"{len(head_starts_m)} head starts for {n} vehicles")
    out = D.copy()
    for v, head in enumerate(head_starts_m):
        add = float(head) / (2.0 if finish_at_start else 1.0)
        s = k + v
        out[s, :] += add
        out[:, s] += add     # the diagonal twice: a route of no stop that finishes at its start, 2 x half
    return out
