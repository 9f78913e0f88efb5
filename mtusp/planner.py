"""``plan()``: wires the stages together and returns a :class:`PlanResult`.

area -> reachable targets -> cover -> candidate points -> distances ->
construction -> Tabu search -> route-graph paths -> taut polylines -> check.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover, disjoint_cover, maximal_cover
from mtusp.distances import Candidates, DistanceOracle, candidates
from mtusp.errors import PlanInputError
from mtusp.grid import build_graph, reachable_mask
from mtusp.paper import paper_tabu
from mtusp.result import Plan, PlanResult, PlanStats, VehiclePlan
from mtusp.routes import RouteGraph
from mtusp.search import SearchResult, construct, nearest_sets, objective, order_by_distance
from mtusp.smooth import build_polyline
from mtusp.stop import AnyOf, Deadline, MaxIterations
from mtusp.tabu import tabu_search
from mtusp.visibility import verify

log = logging.getLogger(__name__)

METHODS = ("tabu", "paper")
COVERS = ("maximal", "disjoint")
NEAREST = 10


def check_inputs(area: Area, starts, sensor_range: float, alpha: float, method: str, cover: str,
                  finish, seconds, iterations) -> list[tuple[int, int]]:
    if len(starts) == 0:
        raise PlanInputError("no vehicle: give at least one start point")
    if not (sensor_range > 0):
        raise PlanInputError(f"sensor range R = {sensor_range:g} must be positive (inf: walls alone limit sight)")
    if not (0.0 <= alpha <= 1.0):
        raise PlanInputError(f"alpha = {alpha:g} must be in [0, 1]")
    if method not in METHODS:
        raise PlanInputError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    if cover not in COVERS:
        raise PlanInputError(f"unknown cover {cover!r}; choose from {', '.join(COVERS)}")
    if finish not in ("free", "start"):
        raise PlanInputError(f"finish {finish!r} must be 'free' or 'start'")
    if seconds is not None and not (seconds > 0):
        raise PlanInputError(f"seconds = {seconds:g} must be positive")
    if iterations is not None and iterations < 0:
        raise PlanInputError(f"iterations = {iterations} must not be negative")
    cells = []
    for k, s in enumerate(starts):
        if len(s) != 2 or not all(math.isfinite(float(t)) for t in s):
            raise PlanInputError(f"start {k + 1} {s!r} is not a point X,Y in metres")
        try:
            r, c = area.cell_of(float(s[0]), float(s[1]))
        except PlanInputError as exc:
            raise PlanInputError(f"start {k + 1}: {exc}") from None
        if not area.free[r, c]:
            raise PlanInputError(f"start {k + 1} ({s[0]:g}, {s[1]:g}) lies in an obstacle (cell row {r}, column {c})")
        cells.append((r, c))
    return cells


def _warm_routes(warm: Plan, vehicle_ids: list[str], cover_rects, area: Area) -> list[list[int]]:
    """Routes from an earlier plan: each survivor keeps the new sets its old path passes, in that order."""
    routes: list[list[int]] = [[] for _ in vehicle_ids]
    taken: set[int] = set()
    old = {v.id: v for v in warm.vehicles}
    for v, vid in enumerate(vehicle_ids):
        if vid not in old:
            continue
        wps = old[vid].waypoints
        u, vv = area.to_grid(wps[:, 0], wps[:, 1])
        rr, cc = np.floor(vv).astype(int), np.floor(u).astype(int)
        firsts = []
        for j, q in enumerate(cover_rects):
            hit = np.flatnonzero(q.contains(rr, cc))
            if len(hit):
                firsts.append((int(hit[0]), j))
        for _, j in sorted(firsts):
            if j not in taken:
                routes[v].append(j)
                taken.add(j)
    return routes


@dataclass(frozen=True)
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


def prepare(area: Area, starts: Sequence[Sequence[float]], sensor_range: float, *, finish: str = "free",
            method: str = "tabu", cover: str = "maximal", unseen: np.ndarray | None = None,
            start_cells: list[tuple[int, int]] | None = None,
            say: Callable[[str], None] = lambda msg: None) -> Instance:
    """Everything the searches need, from the area and the starts (inputs are checked first)."""
    if start_cells is None:
        start_cells = check_inputs(area, starts, sensor_range, 1.0, method, cover, finish, None, None)
    n = len(start_cells)
    if unseen is not None and np.asarray(unseen).shape != area.shape:
        raise PlanInputError(f"unseen mask has shape {np.asarray(unseen).shape}, the map {area.shape}")
    reach = reachable_mask(area, start_cells)
    wanted = area.free if unseen is None else (area.free & np.asarray(unseen, dtype=bool))
    targets = wanted & reach
    unreachable = int((wanted & ~reach).sum())
    if unreachable:
        log.warning("%d free cells cannot be reached by any vehicle; they are left out", unreachable)
        say(f"{unreachable} free cells are unreachable from every start and are left out")
    free = area.free & reach
    if cover == "disjoint":
        cov = disjoint_cover(free, targets, sensor_range, area.resolution)
    else:
        cov = maximal_cover(free, targets, sensor_range, area.resolution, prune=(method != "paper"))
    m = len(cov)
    graph = build_graph(free, area.resolution)
    depots = list(start_cells)
    cand = candidates(cov, depots)
    k_set = cand.n_set_points
    start_nodes = [k_set + v for v in range(n)]
    finish_nodes = start_nodes if finish == "start" else None
    local = 3 * sensor_range if math.isfinite(sensor_range) else math.inf
    if len(cand.cells) * graph.n <= 2e7:
        local = math.inf  # small enough to be exact everywhere
    full_rows = np.zeros(len(cand.cells), dtype=bool)
    full_rows[start_nodes] = True
    say(f"{m} sets ({cov.kind} cover), {k_set} candidate points, {graph.n} free cells; computing distances")
    oracle = DistanceOracle(graph, cand, local, full_rows=full_rows)
    return Instance(area, targets, unreachable, cov, cand, oracle, RouteGraph(oracle, cand.set_nodes, start_nodes,
                    finish_nodes), start_nodes, finish_nodes)


def _reserve(targets: np.ndarray) -> float:
    """Seconds kept back from the search for building the polylines and checking them."""
    return 0.2 + 6e-5 * float(targets.sum())


def _refine_points(area, oracle, cand, targets, sensor_range, starts, start_nodes, finish_nodes, node_routes,
                   alpha, rng, t0, seconds, iterations, say, progress=None):
    """Prune redundant stops by visibility, then search the order of the points that remain."""
    from mtusp.prune import ViewCache, prune_stops

    views = ViewCache(area, cand.cells, targets, sensor_range)
    fixed = [views.point_view(tuple(map(float, s))) for s in starts]
    before = sum(len(r) for r in node_routes)
    node_routes = prune_stops(node_routes, start_nodes, fixed, views, oracle, finish_nodes)
    points = sorted({p for r in node_routes for p in r})
    say(f"kept {len(points)} of {before} surveillance points after the visibility check; reordering them")
    total = SearchResult((), (), 0.0, 0, 0, 0)
    if not points:
        return node_routes, total
    index = {p: k for k, p in enumerate(points)}
    singles = tuple(np.array([p], dtype=np.int64) for p in points)
    rg2 = RouteGraph(oracle, singles, start_nodes, finish_nodes)
    pts = np.array(points)
    point_dist = oracle.D[np.ix_(pts, pts)].astype(float)
    near = nearest_sets(point_dist, NEAREST)
    states = [rg2.build(v, [index[p] for p in r]) for v, r in enumerate(node_routes)]
    crit = []
    if iterations is not None:
        crit.append(MaxIterations(iterations))
    if seconds is not None:
        crit.append(Deadline(t0 + max(seconds - _reserve(targets), 0.0)))
    res = tabu_search(rg2, states, alpha, near, rng, AnyOf(crit), on_best=progress)
    # No second pruning: the search only moves the kept points, and each of them was kept
    # because some cell is seen by it alone.
    return [[points[i] for i in r] for r in res.routes], res


def plan(area: Area, starts: Sequence[Sequence[float]], sensor_range: float, *, alpha: float = 1.0,
         finish: str = "free", seconds: float | None = 10.0, iterations: int | None = None, seed: int = 0,
         method: str = "tabu", cover: str = "maximal", vehicle_ids: Sequence[str] | None = None,
         unseen: np.ndarray | None = None, warm_start: Plan | None = None,
         on_progress: Callable[[str], None] | None = None, set_search_share: float = 0.0) -> PlanResult:
    """Plan minimum-time surveillance of ``area`` by one vehicle per start point.

    ``starts`` are map-frame points in metres. ``seconds`` bounds the whole
    run (the best plan found by then is returned; a first valid plan always
    is); ``iterations`` bounds the search (with ``seed``, reproducible).
    ``unseen`` restricts what must still be seen (replanning); ``warm_start``
    seeds the search with an earlier plan's order. ``method`` "paper" is the
    paper's pairwise-interchange Tabu search on an unpruned cover.

    The default method constructs routes through the sets, drops the
    viewpoints that others already cover, then searches the order of the
    kept viewpoints until the deadline; ``set_search_share`` (0 to 1) gives
    that share of the time to a Tabu search over the sets first. With the
    default 0 a longer run only continues the same search, so for one seed
    more time never gives a longer plan.
    """
    t0 = time.monotonic()
    say = on_progress or (lambda msg: None)
    start_cells = check_inputs(area, starts, sensor_range, alpha, method, cover, finish, seconds, iterations)
    if seconds is None and iterations is None:
        raise PlanInputError("give a time bound (seconds) or an iteration bound, or the search never stops")
    n = len(start_cells)
    ids = list(vehicle_ids) if vehicle_ids is not None else [f"ugv{k + 1}" for k in range(n)]
    if len(ids) != n or len(set(ids)) != n:
        raise PlanInputError(f"need {n} distinct vehicle ids, got {ids}")
    inst = prepare(area, starts, sensor_range, finish=finish, method=method, cover=cover, unseen=unseen,
                   start_cells=start_cells, say=say)
    cov, cand, oracle, rg, targets = inst.cover, inst.cand, inst.oracle, inst.route_graph, inst.targets
    m, k_set, start_nodes, finish_nodes = len(cov), cand.n_set_points, inst.start_nodes, inst.finish_nodes
    unreachable = inst.unreachable_cells
    rng = np.random.default_rng(seed)
    t_setup = time.monotonic() - t0
    routes0 = None
    if m:
        set_dist = oracle.set_distances(cand.set_nodes)
        near = nearest_sets(set_dist, NEAREST)
        start_dist = np.array([oracle.D[np.ix_(s, start_nodes)].min() for s in cand.set_nodes])
        if warm_start is not None:
            routes0 = _warm_routes(warm_start, ids, cov.rects, area)
        states = construct(rg, n, alpha, near, order_by_distance(start_dist), routes0)
    else:
        near = np.zeros((0, 0), dtype=np.int64)
        states = [rg.build(v, []) for v in range(n)]
    first = objective([s.cost for s in states], alpha)[0]
    say(f"first plan after {time.monotonic() - t0:.1f} s: objective {first:.1f}")
    crit = []
    share = set_search_share if method == "tabu" else 1.0
    if not 0.0 <= share <= 1.0:
        raise PlanInputError(f"set_search_share = {share:g} must be in [0, 1]")
    if iterations is not None:
        crit.append(MaxIterations(int(round(iterations * share))))
    if seconds is not None:
        end = t0 + max(seconds - _reserve(targets), 0.0)
        now = time.monotonic()
        # the set search gets its share of what is left; the point search after pruning the rest
        crit.append(Deadline(now + (end - now) * share))
    stop = AnyOf(crit)

    def on_best(it: int, value: float) -> None:
        log.debug("iteration %d: best objective %.2f", it, value)

    last_report = [time.monotonic()]

    def progress(it: int, value: float) -> None:
        on_best(it, value)
        now = time.monotonic()
        if now - last_report[0] > 2.0:
            last_report[0] = now
            say(f"{now - t0:.0f} s, iteration {it}: objective {value:.1f}")

    if m == 0:
        res = SearchResult(tuple(() for _ in range(n)), tuple(0.0 for _ in range(n)), 0.0, 0, 0, 0)
    elif method == "paper":
        res = paper_tabu(rg, [s.seq for s in states], m, alpha, rng, stop, on_best=progress)
    elif share == 0.0:
        costs = tuple(s.cost for s in states)
        res = SearchResult(tuple(tuple(s.seq) for s in states), costs, objective(costs, alpha)[0], 0,
                           rg.evaluations, 0)
    else:
        res = tabu_search(rg, states, alpha, near, rng, stop, on_best=progress)
    node_routes = [rg.choose(v, list(res.routes[v])) for v in range(n)]
    iters, evals, imps = res.iterations, res.evaluations, res.improvements
    if method == "tabu" and m:
        node_routes, extra = _refine_points(area, oracle, cand, targets, sensor_range, starts, start_nodes,
                                            finish_nodes, node_routes, alpha, rng, t0, seconds, iterations, say,
                                            progress)
        iters += extra.iterations
        evals += extra.evaluations
        imps += extra.improvements
    vehicles = []
    for v in range(n):
        fin = (tuple(map(float, starts[v])), start_nodes[v]) if finish == "start" else None
        wps, marks = build_polyline(area, oracle, tuple(map(float, starts[v])), start_nodes[v], node_routes[v], fin)
        vehicles.append(VehiclePlan(ids[v], wps, marks))
    elapsed = time.monotonic() - t0
    stats = PlanStats(sets=m, seconds=round(elapsed, 3), iterations=iters, seed=seed, method=method,
                      cover=cov.kind, candidates=k_set, evaluations=evals, improvements=imps,
                      seconds_setup=round(t_setup, 3), target_cells=int(targets.sum()),
                      unreachable_cells=unreachable, grid=area.shape, resolution=area.resolution)
    the_plan = Plan(tuple(vehicles), float(sensor_range), float(alpha), stats)
    report = verify(area, {v.id: v.waypoints for v in vehicles}, sensor_range, targets, unreachable)
    if not report.ok:
        log.error("plan failed its own check: %s", report.summary())
    obj = objective([v.length_m for v in vehicles], alpha)[0]
    return PlanResult(the_plan, obj, report, cov, area, targets, stats)
