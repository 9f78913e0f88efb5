"""The sets methods' stages (tabu, paper): a convex cover, its candidate points, a search over the sets.

area -> reachable targets -> cover -> candidate points -> distances (:func:`prepare`)
-> construction (:func:`first_plan`) -> Tabu search over sets (:func:`search_sets`; the paper's method
here) -> route-graph nodes -> viewpoint pruning -> Tabu search over viewpoints (:func:`refine_points`,
method tabu) -> taut polylines (:func:`polylines`). :class:`SetsStages` runs them as the pipeline's
stages (:mod:`mtusp.pipeline`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from mtusp.area import Area
from mtusp.budget import Progress, stop_at
from mtusp.construct import construct, nearest_sets, order_by_distance
from mtusp.cover import Cover, disjoint_cover, maximal_cover
from mtusp.distances import Candidates, DistanceOracle, candidates
from mtusp.document import Plan, VehiclePlan
from mtusp.grid import build_graph, reachable_mask
from mtusp.objective import SearchResult, objective
from mtusp.paper import paper_tabu
from mtusp.params import PlanParams, check_unseen, start_cells as checked_cells
from mtusp.pipeline import Record, Request, Searched, SetUp, targets_of
from mtusp.prune import ViewCache, prune_stops
from mtusp.routes import RouteGraph, RouteState
from mtusp.tabu import tabu_search
from mtusp.taut import build_polyline
from mtusp.variants import CoverKind, Finish, Method

NEAREST = 10  # each set's nearest sets the search's moves look at


def _warm_routes(warm: Plan, vehicle_ids: list[str], cover_rects, area: Area) -> list[list[int]]:
    """Routes from an earlier plan: each survivor keeps the new sets its old path passes, in that order."""
    routes: list[list[int]] = [[] for _ in vehicle_ids]
    taken: set[int] = set()
    old = {vp.id: vp for vp in warm.vehicles}
    for vi, vid in enumerate(vehicle_ids):
        if vid not in old:
            continue
        wps = old[vid].waypoints
        u, v = area.to_grid(wps[:, 0], wps[:, 1])
        rr, cc = np.floor(v).astype(int), np.floor(u).astype(int)
        firsts = []
        for j, q in enumerate(cover_rects):
            hit = np.flatnonzero(q.contains(rr, cc))
            if len(hit):
                firsts.append((int(hit[0]), j))
        for _, j in sorted(firsts):
            if j not in taken:
                routes[vi].append(j)
                taken.add(j)
    return routes


@dataclass(frozen=True, kw_only=True)
class Instance:
    """One planning problem, set up: the cover, its candidate points, distances and route graph."""

    area: Area
    targets: np.ndarray
    unreachable_cells: int
    cover: Cover
    cand: Candidates
    oracle: DistanceOracle
    route_graph: RouteGraph
    start_nodes: list[int]
    finish_nodes: list[int] | None
    sensor_range_m: float


def prepare(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, finish: str = Finish.FREE,
            method: str = Method.TABU, cover: str = CoverKind.MAXIMAL, unseen: np.ndarray | None = None,
            start_cells: list[tuple[int, int]] | None = None,
            say: Callable[[str], None] = lambda msg: None) -> Instance:
    """Everything the searches need, from the area and the starts (inputs are checked first, unless
    ``start_cells`` says the pipeline did)."""
    if start_cells is None:
        params = PlanParams(sensor_range_m=sensor_range_m, method=method, cover=cover, finish=finish)
        method, cover, finish = params.method, params.cover, params.finish
        start_cells = checked_cells(area, starts)
        check_unseen(area, unseen)
    n = len(start_cells)
    reach = reachable_mask(area, start_cells)
    targets, unreachable = targets_of(area, reach, unseen, say)
    free = area.free & reach
    if cover == CoverKind.DISJOINT:
        cov = disjoint_cover(free, targets, sensor_range_m, area.resolution)
    else:
        cov = maximal_cover(free, targets, sensor_range_m, area.resolution, prune=(method != Method.PAPER))
    m = len(cov)
    graph = build_graph(free, area.resolution)
    depots = list(start_cells)
    cand = candidates(cov, depots)
    k_set = cand.n_set_points
    start_nodes = [k_set + vi for vi in range(n)]
    finish_nodes = start_nodes if finish == Finish.START else None
    local = 3 * sensor_range_m if math.isfinite(sensor_range_m) else math.inf
    if len(cand.cells) * graph.n <= 2e7:
        local = math.inf  # small enough to be exact everywhere
    full_rows = np.zeros(len(cand.cells), dtype=bool)
    full_rows[start_nodes] = True
    say(f"{m} sets ({cov.kind} cover), {k_set} candidate points, {graph.n} free cells; computing distances")
    oracle = DistanceOracle(graph, cand, local, full_rows=full_rows)
    return Instance(area=area, targets=targets, unreachable_cells=unreachable, cover=cov, cand=cand, oracle=oracle,
                    route_graph=RouteGraph(oracle, cand.set_nodes, start_nodes, finish_nodes),
                    start_nodes=start_nodes, finish_nodes=finish_nodes, sensor_range_m=float(sensor_range_m))


def first_plan(inst: Instance, n_vehicles: int, alpha: float,
               warm_routes: list[list[int]] | None) -> tuple[list[RouteState], np.ndarray]:
    """The constructed routes through the sets, and each set's nearest sets (for the search's moves)."""
    rg, cand, oracle = inst.route_graph, inst.cand, inst.oracle
    if not len(inst.cover):
        return [rg.build(vi, []) for vi in range(n_vehicles)], np.zeros((0, 0), dtype=np.int64)
    near = nearest_sets(oracle.set_distances(cand.set_nodes), NEAREST)
    start_dist = np.array([oracle.D[np.ix_(s, inst.start_nodes)].min() for s in cand.set_nodes])
    states = construct(rg, n_vehicles, alpha=alpha, near=near, order=order_by_distance(start_dist),
                       routes=warm_routes)
    return states, near


def search_sets(inst: Instance, states: list[RouteState], near: np.ndarray, *, method: Method, share: float,
                alpha: float, rng: np.random.Generator, stop: AnyOf, on_best: Callable[[int, float], None]
                ) -> SearchResult:
    """The search over the sets: the paper's method, or ours for its ``share`` of the budget (none at 0)."""
    rg, n = inst.route_graph, len(states)
    if not len(inst.cover):
        return SearchResult(tuple(() for _ in range(n)), tuple(0.0 for _ in range(n)), 0.0, 0, 0, 0)
    if method == Method.PAPER:
        return paper_tabu(rg, [s.seq for s in states], alpha=alpha, rng=rng, stop=stop, on_best=on_best)
    if share == 0.0:
        costs = tuple(s.cost for s in states)
        return SearchResult(tuple(tuple(s.seq) for s in states), costs, objective(costs, alpha)[0], 0,
                            rg.evaluations, 0)
    return tabu_search(rg, states, alpha=alpha, near=near, rng=rng, stop=stop, on_best=on_best)


@dataclass(frozen=True, kw_only=True)
class PointSearch:
    """What the viewpoint stage needs: the instance, the routes of chosen nodes, and its budget."""

    inst: Instance
    starts: tuple[tuple[float, float], ...]  # map frame, metres
    node_routes: list[list[int]]  # candidate nodes, one list per vehicle
    alpha: float
    rng: np.random.Generator
    iterations: int | None
    deadline: float | None  # time.monotonic() value
    say: Callable[[str], None]
    on_best: Callable[[int, float], None] | None = None


def refine_points(job: PointSearch) -> tuple[list[list[int]], SearchResult]:
    """Prune redundant stops by visibility, then search the order of the points that remain."""
    inst = job.inst
    oracle, start_nodes, finish_nodes = inst.oracle, inst.start_nodes, inst.finish_nodes
    views = ViewCache(inst.area, inst.cand.cells, inst.targets, inst.sensor_range_m)
    fixed = [views.point_view(s) for s in job.starts]
    before = sum(len(r) for r in job.node_routes)
    node_routes = prune_stops(job.node_routes, start_nodes, fixed, views, oracle, finish_nodes)
    points = sorted({p for r in node_routes for p in r})
    job.say(f"kept {len(points)} of {before} surveillance points after the visibility check; reordering them")
    if not points:
        return node_routes, SearchResult((), (), 0.0, 0, 0, 0)
    index = {p: k for k, p in enumerate(points)}
    singles = tuple(np.array([p], dtype=np.int64) for p in points)
    rg_points = RouteGraph(oracle, singles, start_nodes, finish_nodes)
    pts = np.array(points)
    near = nearest_sets(oracle.D[np.ix_(pts, pts)].astype(float), NEAREST)
    states = [rg_points.build(vi, [index[p] for p in r]) for vi, r in enumerate(node_routes)]
    res = tabu_search(rg_points, states, alpha=job.alpha, near=near, rng=job.rng,
                      stop=stop_at(job.iterations, job.deadline), on_best=job.on_best)
    # No second pruning: the search only moves the kept points, and each of them was kept
    # because some cell is seen by it alone.
    return [[points[i] for i in r] for r in res.routes], res


def polylines(inst: Instance, starts: tuple[tuple[float, float], ...], ids: list[str],
              node_routes: list[list[int]], finish: Finish) -> tuple[VehiclePlan, ...]:
    """Each vehicle's route nodes joined by grid paths pulled taut: the waypoints it drives."""
    vehicles = []
    for vi, start in enumerate(starts):
        fin = (start, inst.start_nodes[vi]) if finish == Finish.START else None
        wps, marks = build_polyline(inst.area, inst.oracle, start, inst.start_nodes[vi], node_routes[vi], fin)
        vehicles.append(VehiclePlan(id=ids[vi], waypoints=wps, surveillance=marks))
    return tuple(vehicles)




class SetsStages:
    """The pipeline's stages for the methods tabu and paper (one object per plan: it keeps what a stage
    hands the next)."""

    def __init__(self) -> None:
        self.inst: Instance | None = None
        self.states: list[RouteState] = []
        self.near = np.zeros((0, 0), dtype=np.int64)
        self.node_routes: list[list[int]] = []

    def set_up(self, req: Request) -> SetUp:
        p = req.params
        self.inst = prepare(req.area, req.starts, p.seen_range_m, finish=p.finish, method=p.method, cover=p.cover,
                            unseen=req.unseen, start_cells=req.start_cells, say=req.say)
        self.rng = np.random.default_rng(p.seed)
        return SetUp(area=req.area, targets=self.inst.targets, unreachable_cells=self.inst.unreachable_cells)

    def construct(self, req: Request, setup: SetUp) -> float:
        inst, alpha = self.inst, req.params.alpha
        warm_routes = None
        if req.warm_start is not None and len(inst.cover):
            warm_routes = _warm_routes(req.warm_start, req.ids, inst.cover.rects, req.area)
        self.states, self.near = first_plan(inst, req.n, alpha, warm_routes)
        first = objective([s.cost for s in self.states], alpha)[0]
        req.say(f"first plan after {req.budget.took_s():.1f} s: objective {first:.1f}")
        return req.reserve_s(inst.targets)

    def search(self, req: Request, setup: SetUp, end: float | None, progress: Progress) -> Searched:
        """The set search gets its share of what is left; the point search after pruning the rest."""
        inst, p = self.inst, req.params
        now = time.monotonic()
        share = p.share
        set_stop = stop_at(None if p.iterations is None else int(round(p.iterations * share)),
                           None if end is None else now + (end - now) * share)
        res = search_sets(inst, self.states, self.near, method=p.method, share=share, alpha=p.alpha, rng=self.rng,
                          stop=set_stop, on_best=progress)
        self.node_routes = [inst.route_graph.choose(vi, list(res.routes[vi])) for vi in range(req.n)]
        done = [res]
        if p.method is Method.TABU and len(inst.cover):
            self.node_routes, extra = refine_points(PointSearch(
                inst=inst, starts=req.starts, node_routes=self.node_routes, alpha=p.alpha, rng=self.rng,
                iterations=p.iterations, deadline=end, say=req.say, on_best=progress))
            done.append(extra)
        return Searched(iterations=sum(r.iterations for r in done), evaluations=sum(r.evaluations for r in done),
                        improvements=sum(r.improvements for r in done))

    def polylines(self, req: Request, setup: SetUp) -> tuple[VehiclePlan, ...]:
        return polylines(self.inst, req.starts, req.ids, self.node_routes, req.params.finish)

    def record(self, req: Request, setup: SetUp, searched: Searched) -> Record:
        inst = self.inst
        return Record(sets=len(inst.cover), cover_kind=inst.cover.kind, candidates=inst.cand.n_set_points, extra={},
                      cover=inst.cover)
