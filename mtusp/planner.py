"""``plan()``: wires the stages together and returns a :class:`PlanResult`.

area -> reachable targets -> cover -> candidate points -> distances (``prepare``)
-> construction -> Tabu search over sets (optional; the paper's method here)
-> route-graph nodes -> viewpoint pruning -> Tabu search over viewpoints
-> taut polylines -> check. Each stage is a module; this one only wires them.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover, disjoint_cover, maximal_cover
from mtusp.distances import Candidates, DistanceOracle, candidates
from mtusp.drivable import check_driven, drive_paths, shaping_reserve_s, with_driven
from mtusp.errors import PlanInputError
from mtusp.construct import construct, nearest_sets, order_by_distance
from mtusp.grid import build_graph, reachable_mask
from mtusp.objective import SearchResult, objective
from mtusp.paper import paper_tabu
from mtusp.prune import ViewCache, prune_stops
from mtusp.result import Plan, PlanResult, PlanStats, VehiclePlan
from mtusp.routes import RouteGraph, RouteState
from mtusp.separation import TOLERANCE, SeparationReport, Window, with_separation
from mtusp.stop import AnyOf, Deadline, MaxIterations
from mtusp.tabu import tabu_search
from mtusp.taut import build_polyline
from mtusp.timedstage import Separation, separation_reserve_s, separation_job, timed_and_separated
from mtusp.vehicle import VehicleModel
from mtusp.viewsearch import SearchConfig, first_routes, search as view_search
from mtusp.viewreplay import STATS_KEY as REPLAY_KEY, ViewReplay
from mtusp.budget import cuts
from mtusp.viewsetup import ViewInstance, coarse_factor, coarse_mask, prepare_views, problem
from mtusp.visibility import verify
from mtusp.maps import coarsen

log = logging.getLogger(__name__)

METHODS = ("views", "tabu", "paper")
COVERS = ("maximal", "disjoint")
NEAREST = 10
MIN_SETUP_S = 0.1  # the least the view set-up gets, even when the budget is spent (see _plan_views)


def check_inputs(area: Area, starts, sensor_range_m: float, *, alpha: float = 1.0, method: str = "tabu",
                 cover: str = "maximal", finish: str = "free", time_limit_s: float | None = None,
                 iterations: int | None = None) -> list[tuple[int, int]]:
    """The start cells (row, column), once every input is checked; raises :class:`PlanInputError` naming the bad one."""
    if len(starts) == 0:
        raise PlanInputError("no vehicle: give at least one start point")
    if not (sensor_range_m > 0):
        raise PlanInputError(f"sensor range R = {sensor_range_m:g} must be positive (inf: walls alone limit sight)")
    if not (0.0 <= alpha <= 1.0):
        raise PlanInputError(f"alpha = {alpha:g} must be in [0, 1]")
    if method not in METHODS:
        raise PlanInputError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    if cover not in COVERS:
        raise PlanInputError(f"unknown cover {cover!r}; choose from {', '.join(COVERS)}")
    if finish not in ("free", "start"):
        raise PlanInputError(f"finish {finish!r} must be 'free' or 'start'")
    if time_limit_s is not None and not (time_limit_s > 0):
        raise PlanInputError(f"time limit = {time_limit_s:g} s must be positive")
    if time_limit_s is not None and not math.isfinite(time_limit_s):
        raise PlanInputError(f"time limit = {time_limit_s:g} s must be finite (give an iteration bound instead)")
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
        from mtusp.visibility import segment_free

        if not segment_free(area, (float(s[0]), float(s[1])), area.cell_center(r, c)):
            # on the edge or corner of an obstacle cell: the first leg would touch it
            raise PlanInputError(f"start {k + 1} ({s[0]:g}, {s[1]:g}) touches an obstacle (on the edge of a blocked "
                                 f"cell); move it inside the free cell row {r}, column {c}")
        cells.append((r, c))
    return cells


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


def prepare(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, finish: str = "free",
            method: str = "tabu", cover: str = "maximal", unseen: np.ndarray | None = None,
            start_cells: list[tuple[int, int]] | None = None,
            say: Callable[[str], None] = lambda msg: None) -> Instance:
    """Everything the searches need, from the area and the starts (inputs are checked first)."""
    if start_cells is None:
        start_cells = check_inputs(area, starts, sensor_range_m, method=method, cover=cover, finish=finish)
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
        cov = disjoint_cover(free, targets, sensor_range_m, area.resolution)
    else:
        cov = maximal_cover(free, targets, sensor_range_m, area.resolution, prune=(method != "paper"))
    m = len(cov)
    graph = build_graph(free, area.resolution)
    depots = list(start_cells)
    cand = candidates(cov, depots)
    k_set = cand.n_set_points
    start_nodes = [k_set + vi for vi in range(n)]
    finish_nodes = start_nodes if finish == "start" else None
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


def _reserve(targets: np.ndarray) -> float:
    """Seconds kept back from the search for building the polylines and checking them."""
    return 0.2 + 6e-5 * float(targets.sum())


def _stop(iterations: int | None, deadline: float | None) -> AnyOf:
    """Stop after ``iterations`` (if given) or at the monotonic time ``deadline`` (if given)."""
    crit = []
    if iterations is not None:
        crit.append(MaxIterations(iterations))
    if deadline is not None:
        crit.append(Deadline(deadline))
    return AnyOf(crit)


class _Progress:
    """The searches' ``on_best``: a debug log line each time, a progress message every two seconds."""

    def __init__(self, t0: float, say: Callable[[str], None]) -> None:
        self.t0, self.say, self.last = t0, say, time.monotonic()

    def __call__(self, it: int, value: float) -> None:
        log.debug("iteration %d: best objective %.2f", it, value)
        now = time.monotonic()
        if now - self.last > 2.0:
            self.last = now
            self.say(f"{now - self.t0:.0f} s, iteration {it}: objective {value:.1f}")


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


def search_sets(inst: Instance, states: list[RouteState], near: np.ndarray, *, method: str, share: float,
                alpha: float, rng: np.random.Generator, stop: AnyOf, on_best: Callable[[int, float], None]
                ) -> SearchResult:
    """The search over the sets: the paper's method, or ours for its ``share`` of the budget (none at 0)."""
    rg, n = inst.route_graph, len(states)
    if not len(inst.cover):
        return SearchResult(tuple(() for _ in range(n)), tuple(0.0 for _ in range(n)), 0.0, 0, 0, 0)
    if method == "paper":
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
                      stop=_stop(job.iterations, job.deadline), on_best=job.on_best)
    # No second pruning: the search only moves the kept points, and each of them was kept
    # because some cell is seen by it alone.
    return [[points[i] for i in r] for r in res.routes], res


def polylines(inst: Instance, starts: tuple[tuple[float, float], ...], ids: list[str],
              node_routes: list[list[int]], finish: str) -> tuple[VehiclePlan, ...]:
    """Each vehicle's route nodes joined by grid paths pulled taut: the waypoints it drives."""
    vehicles = []
    for vi, start in enumerate(starts):
        fin = (start, inst.start_nodes[vi]) if finish == "start" else None
        wps, marks = build_polyline(inst.area, inst.oracle, start, inst.start_nodes[vi], node_routes[vi], fin)
        vehicles.append(VehiclePlan(id=ids[vi], waypoints=wps, surveillance=marks))
    return tuple(vehicles)


def _timed(area: Area, vehicles: tuple, model: VehicleModel, sep: Separation, t0: float,
           time_limit_s: float | None, asked_range_m: float, alpha: float) -> tuple[Plan, SeparationReport | None, dict]:
    """The shaped routes as a plan, timed and (with a separation) deconflicted within the budget
    (:func:`mtusp.timedstage.timed_and_separated`)."""
    shaped = Plan(vehicles=vehicles, sensor_range_m=asked_range_m, alpha=float(alpha), vehicle=model)
    job = separation_job(sep, t0, time_limit_s, len(vehicles), shaped.total_m)
    return timed_and_separated(shaped, job, area)


def _checked(area: Area, vehicles: tuple, model: VehicleModel, sensor_range_m: float, targets: np.ndarray,
             unreachable: int, undrivable: dict, sep_report: SeparationReport | None):
    """The plan's own check: coverage and segments, the driven paths, the separation."""
    paths = {vp.id: vp.waypoints for vp in vehicles}
    report = verify(area, paths, sensor_range_m, targets, unreachable)
    report = with_driven(report, check_driven(area, paths, model, undrivable, {vp.id: vp.reverse for vp in vehicles}))
    return with_separation(report, sep_report)


def _vehicle_ids(vehicle_ids: Sequence[str] | None, n: int) -> list[str]:
    ids = list(vehicle_ids) if vehicle_ids is not None else [f"ugv{k + 1}" for k in range(n)]
    if len(ids) != n or len(set(ids)) != n:
        raise PlanInputError(f"need {n} distinct vehicle ids, got {ids}")
    return ids


def _coarse_area(area: Area, starts, factor: int, say: Callable[[str], None]) -> Area:
    """``area`` on cells ``factor`` times larger (less when a start would fall in a blocked coarse cell)."""
    while factor > 1:
        coarse = coarsen(area, factor * area.resolution)
        cells = [coarse.cell_of(float(x), float(y)) for x, y in starts]
        if all(coarse.free[r, c] for r, c in cells):
            msg = (f"map too large for the time limit: planning on {coarse.resolution:g} m cells "
                   f"({coarse.shape[0]} x {coarse.shape[1]}) instead of {area.resolution:g} m")
            log.warning(msg)
            say(msg)
            return coarse
        factor -= 1
    return area


def _warm_views(warm: Plan, ids: list[str], table_cells: np.ndarray, area: Area) -> list[list[int]]:
    """Each survivor's earlier surveillance points that are candidates, in order."""
    index = {(int(r), int(c)): k for k, (r, c) in enumerate(table_cells)}
    old = {vp.id: vp for vp in warm.vehicles}
    routes: list[list[int]] = []
    taken: set[int] = set()
    for vid in ids:
        route: list[int] = []
        if vid in old:
            vp = old[vid]
            pts = vp.waypoints[list(vp.surveillance)] if len(vp.surveillance) else np.zeros((0, 2))
            for x, y in pts:
                u, v = area.to_grid(float(x), float(y))
                k = index.get((int(np.floor(v)), int(np.floor(u))))
                if k is not None and k not in taken:
                    route.append(k)
                    taken.add(k)
        routes.append(route)
    return routes


class _HardStop:
    """The local searches' stop: the monotonic time ``end`` passed (``fired``: the number of the
    check that first saw it), or, replaying, check number ``after`` reached."""

    def __init__(self, end: float | None, after: int | None) -> None:
        self.end, self.after = end, after
        self.checks = 0
        self.fired: int | None = None

    def __call__(self) -> bool:
        self.checks += 1
        if self.fired is None and ((self.after is not None and self.checks >= self.after)
                                   or (self.end is not None and time.monotonic() > self.end)):
            self.fired = self.checks
        return self.fired is not None


def _plan_views(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, alpha: float, finish: str,
                time_limit_s: float | None, iterations: int | None, seed: int, ids: list[str],
                unseen: np.ndarray | None, warm_start: Plan | None, reuse: ViewInstance | None,
                model: VehicleModel, t0: float, cpu0: float, say: Callable[[str], None],
                asked_range_m: float, sep: Separation, replay: ViewReplay | None = None) -> PlanResult:
    """The default method: lattice viewpoints, a detour-weighted cover, the coverage-aware search.

    Every decision the deadline makes is recorded in ``stats`` (:mod:`mtusp.viewreplay`); ``replay``
    takes such a record as explicit bounds instead. ``t0`` and ``cpu0`` are the wall and this thread's
    CPU clocks when the caller's budget started; ``sensor_range_m`` is the range the views use (the vehicle's view
    margin taken off ``asked_range_m``, which the plan keeps)."""
    entered = time.monotonic()
    start_cells = check_inputs(area, starts, sensor_range_m, alpha=alpha, finish=finish)
    n = len(start_cells)
    start_xy = tuple((float(s[0]), float(s[1])) for s in starts)
    if unseen is not None and np.asarray(unseen).shape != area.shape:
        raise PlanInputError(f"unseen mask has shape {np.asarray(unseen).shape}, the map {area.shape}")
    given = area
    if reuse is not None and not reuse.fits(area, starts, sensor_range_m):
        log.info("the instance given for reuse does not fit this request; setting up afresh")
        reuse = None
    if reuse is None:
        factor = coarse_factor(int(area.free.sum()), time_limit_s) if replay is None else replay.coarsen
        if factor > 1:
            area = _coarse_area(area, starts, factor, say)
    else:
        area = reuse.area
    if area is not given:  # planned on coarser cells: the starts and the unseen mask follow
        start_cells = check_inputs(area, starts, sensor_range_m, alpha=alpha, finish=finish)
        if unseen is not None:
            unseen = coarse_mask(np.asarray(unseen, dtype=bool), given, area)
    now = reachable_mask(area, start_cells)  # what these vehicles reach (a replan's survivors may reach less)
    reach = reuse.reach if reuse is not None else now
    wanted = area.free if unseen is None else (area.free & np.asarray(unseen, dtype=bool))
    targets = wanted & now
    unreachable = int((wanted & ~now).sum())
    if unreachable:
        log.warning("%d free cells cannot be reached by any vehicle; they are left out", unreachable)
        say(f"{unreachable} free cells are unreachable from every start and are left out")
    reserve_s = _reserve(targets) + shaping_reserve_s(model, n) + separation_reserve_s(sep.separation_m, n)
    end = None if time_limit_s is None else t0 + max(time_limit_s - reserve_s, 0.0)
    if reuse is None:
        # the set-up gets a share of what is left when it begins (time the caller spent before, a
        # process's start and imports, is gone for it and for the search alike), and at least
        # MIN_SETUP_S: with less the cover has only the coarse levels, whose plans are far longer
        # (76 m instead of 46 m on a 969-cell hall) and for a car may not be drivable
        begun = time.monotonic()
        setup_deadline = None if end is None else begun + max(0.4 * (end - begun), MIN_SETUP_S)
        hubs = 48 if time_limit_s is None else int(min(max(5 * time_limit_s, 12), 48))  # full rows cost time
        if replay is not None:
            hubs = replay.hubs
        inst = prepare_views(area, reach, sensor_range_m, deadline=setup_deadline, source=given, hubs=hubs,
                             view_limit=None if replay is None else replay.view_limit)
        lv = inst.table.levels
        say(f"{inst.table.n} candidate viewpoints (lattice stride {inst.table.stride}; per level {list(lv)}), "
            f"{inst.graph.n} free cells, set up in {inst.setup_s:.1f} s")
    else:
        inst = reuse
    prob, paths_oracle = problem(inst, start_cells, start_xy, targets=targets, alpha=alpha,
                                 finish_at_start=(finish == "start"))
    t_setup = time.monotonic() - t0
    rng = np.random.default_rng(seed)
    warm = _warm_views(warm_start, ids, inst.table.cells, area) if warm_start is not None else None
    st = first_routes(prob, rng, warm)
    say(f"first plan after {time.monotonic() - t0:.1f} s: objective {objective(list(st.lengths), alpha)[0]:.1f}")
    if time_limit_s is not None:  # kept back for polylines, driven paths and the check: now the stops are known
        points = sum(len(r) for r in st.routes)
        # on a busy machine every step takes longer: scale by wall over this thread's CPU time so far
        # (what follows is single-threaded computation; the process's CPU time would count the set-up's
        # distance workers and make a loaded machine look idle)
        slow = min(max((time.monotonic() - t0) / max(time.thread_time() - cpu0, 1e-3), 1.0), 6.0)
        # 0.8 ms a stop: the polylines, driven paths and check take 0.2-0.5 ms a waypoint of CPU, and a
        # cluttered map's route has about two waypoints a stop (random-64-64-20: 0.16-0.22 s for 195)
        reserve_s = slow * (0.03 + 0.0008 * points + 1e-6 * float(targets.sum()) + shaping_reserve_s(model, n, points)
                            + separation_reserve_s(sep.separation_m, n, float(sum(st.lengths)), time_limit_s))
        end = t0 + max(time_limit_s - reserve_s, 0.0)
    progress = _Progress(t0, say)
    hard = _HardStop(end, None if replay is None else replay.local_checks)
    res = view_search(prob, st, rng=rng, stop=_stop(iterations, end), on_best=progress, hard_stop=hard,
                      config=SearchConfig())
    k = inst.table.n
    t_search = time.monotonic()
    vehicles = []
    for vi, start in enumerate(start_xy):
        fin = (start, k + vi) if finish == "start" else None
        wps, marks = build_polyline(area, paths_oracle, start, k + vi, list(res.routes[vi]), fin, legs=inst.legs)
        vehicles.append(VehiclePlan(id=ids[vi], waypoints=wps, surveillance=marks))
    t_poly = time.monotonic()
    vehicles, undrivable = drive_paths(area, tuple(vehicles), model, sensor_range_m,
                                       None if time_limit_s is None else t0 + time_limit_s)
    t_drive = time.monotonic()
    shaped, sep_report, sep_stats = _timed(area, vehicles, model, sep, t0, time_limit_s, asked_range_m, alpha)
    vehicles = shaped.vehicles
    elapsed = time.monotonic() - t0
    stats = PlanStats(sets=0, elapsed_s=round(elapsed, 3), iterations=res.iterations, seed=seed, method="views",
                      cover="lattice", candidates=k, evaluations=res.moves, improvements=res.improvements,
                      setup_s=round(t_setup, 3), target_cells=int(targets.sum()), unreachable_cells=unreachable,
                      grid=area.shape, resolution_m=area.resolution,
                      extra={REPLAY_KEY: ViewReplay(coarsen=int(round(area.resolution / given.resolution)),
                                                    hubs=inst.hubs, view_limit=inst.view_limit,
                                                    local_checks=hard.fired).to_json(), **sep_stats})
    the_plan = dataclasses.replace(shaped, stats=stats)
    report = _checked(area, vehicles, model, sensor_range_m, targets, unreachable, undrivable, sep_report)
    log.info("after the search: polylines %.2f s, driven paths %.2f s, check %.2f s (reserved %.2f s)",
             t_poly - t_search, t_drive - t_poly, time.monotonic() - t_drive, reserve_s)
    if not report.ok:
        log.error("plan failed its own check: %s", report.summary())
    took = time.monotonic() - t0
    cut = () if time_limit_s is None else cuts(
        complete_setup=inst.table.complete, candidates=k,
        iterations=res.iterations, merged=int(round(area.resolution / given.resolution)))
    if cut:  # a warning when the plan is late, else for the record
        log.log(logging.WARNING if took > 1.05 * time_limit_s + 0.05 else logging.INFO, "the %.2f s budget cut: %s",
                time_limit_s, "; ".join(cut))
    if time_limit_s is not None and took > 1.05 * time_limit_s + 0.05:
        before = entered - t0            # spent before planning began (a command's start and imports)
        why = (f"{before:.2f} s of it went before planning began (the process's start and imports), and "
               if before >= 0.05 else "")
        log.warning("took %.2f s of a %.2f s budget: %sthe set-up, the first plan and the checks need the rest here",
                    took, time_limit_s, why)
        say(f"took {took:.1f} s, over the {time_limit_s:g} s asked: {why}on this map the set-up, the first plan "
            f"and the checks alone need the rest" + (f" (cut: {'; '.join(cut)})" if cut else ""))
    obj = objective([vp.length_m for vp in vehicles], alpha)[0]
    cover_rec = Cover(rects=(), kind="lattice", sensor_range_m=float(sensor_range_m), resolution_m=area.resolution)
    return PlanResult(the_plan, obj, report, cover_rec, area, targets, stats, reuse=inst)


def plan(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, alpha: float = 1.0,
         finish: str = "free", time_limit_s: float | None = 10.0, iterations: int | None = None, seed: int = 0,
         method: str = "views", cover: str = "maximal", vehicle_ids: Sequence[str] | None = None,
         unseen: np.ndarray | None = None, warm_start: Plan | None = None,
         on_progress: Callable[[str], None] | None = None, set_search_share: float = 0.0,
         vehicle: VehicleModel | None = None, reuse: ViewInstance | None = None,
         replay: ViewReplay | None = None, started: float | None = None, separation_m: float | None = None,
         separation_tolerance: float = TOLERANCE) -> PlanResult:
    """Plan minimum-time surveillance of ``area`` by one vehicle per start point.

    ``starts`` are map-frame points in metres; ``sensor_range_m`` is the
    sensor range in metres (``math.inf``: walls alone limit sight).
    ``time_limit_s`` bounds the whole run (the best plan found by then is
    returned; a first valid plan always is); ``iterations`` bounds the search
    (with ``seed``, reproducible). ``unseen`` restricts what must still be
    seen (replanning); ``warm_start`` seeds the search with an earlier plan's
    order. ``method`` "paper" is the paper's pairwise-interchange Tabu search
    on an unpruned cover.

    The default method constructs routes through the sets, drops the
    viewpoints that others already cover, then searches the order of the
    kept viewpoints until the deadline; ``set_search_share`` (0 to 1) gives
    that share of the time to a Tabu search over the sets first. With the
    default 0 a longer run only continues the same search, so for one seed
    more time never gives a longer plan.

    ``vehicle`` (default: a skid rover keeping 0.2 m clearance) shapes each taut
    polyline into the path that vehicle drives (:mod:`mtusp.drivable`); the
    waypoints, lengths and the check are those of the driven path. ``area`` is
    the free space of the robot's centre (obstacles already inflated by
    ``vehicle.robot_radius_m``).

    ``replay`` (method "views"): the record of a logged plan's deadline decisions
    (``ViewReplay.from_stats(plan.stats)``); with that plan's inputs,
    ``iterations=<its iterations>`` and ``time_limit_s=None`` it gives the identical plan.

    ``started`` (a ``time.monotonic()`` reading, default now) is when the budget began: a
    command line passes its process's start, so that ``time_limit_s`` bounds the whole command.

    Every route is timed (:mod:`mtusp.timing`: ``times_s``). With ``separation_m`` (the gap kept
    between the bodies, discs of ``vehicle.robot_radius_m``) the routes are deconflicted
    (:mod:`mtusp.deconflict`: holds at waypoints, ``holds_s``) within ``separation_tolerance``
    (+-20 % in time) and the check verifies it (:mod:`mtusp.separation`).
    """
    t0, cpu0 = time.monotonic(), time.thread_time()  # this thread's: see _plan_views' reserve
    if started is not None:
        if not (math.isfinite(started) and started <= t0):
            raise PlanInputError(f"started = {started!r} must be a time.monotonic() reading from the past")
        # the CPU time since then is at most this process's: taken as busy all along unless it used
        # less CPU than that in all (a command's start on a busy machine: the slowness it shows counts)
        t0, cpu0 = started, max(cpu0 - (t0 - started), 0.0)
    say = on_progress or (lambda msg: None)
    start_cells = check_inputs(area, starts, sensor_range_m, alpha=alpha, method=method, cover=cover, finish=finish,
                               time_limit_s=time_limit_s, iterations=iterations)
    if time_limit_s is None and iterations is None:
        raise PlanInputError("give a time bound (time_limit_s) or an iteration bound, or the search never stops")
    model = VehicleModel() if vehicle is None else vehicle
    if not isinstance(model, VehicleModel):
        raise PlanInputError(f"vehicle must be a VehicleModel, not {type(model).__name__}")
    # the views (and the check) use the range less the vehicle's view margin; the plan keeps the range asked
    asked_range_m = float(sensor_range_m)
    sensor_range_m = model.seen_range_m(asked_range_m)
    share = set_search_share if method != "paper" else 1.0
    if not 0.0 <= share <= 1.0:
        raise PlanInputError(f"set_search_share = {share:g} must be in [0, 1]")
    if replay is not None and (method != "views" or not isinstance(replay, ViewReplay)):
        raise PlanInputError(f"replay = {replay!r} needs method 'views' and a ViewReplay (method {method!r})")
    n = len(start_cells)
    ids = _vehicle_ids(vehicle_ids, n)
    if separation_m is not None and not (math.isfinite(separation_m) and separation_m >= 0):
        raise PlanInputError(f"separation = {separation_m!r} m must be a finite number >= 0")
    if not 0.0 <= separation_tolerance < 1.0:
        raise PlanInputError(f"separation tolerance = {separation_tolerance!r} must be in [0, 1)")
    sep = Separation(separation_m=None if separation_m is None else float(separation_m),
                     window=Window(tolerance=float(separation_tolerance)))
    if method == "views":
        return _plan_views(area, starts, sensor_range_m, alpha=alpha, finish=finish, time_limit_s=time_limit_s,
                           iterations=iterations, seed=seed, ids=ids, unseen=unseen, warm_start=warm_start,
                           reuse=reuse, model=model, t0=t0, cpu0=cpu0, say=say, replay=replay,
                           asked_range_m=asked_range_m, sep=sep)
    start_xy = tuple((float(s[0]), float(s[1])) for s in starts)
    inst = prepare(area, starts, sensor_range_m, finish=finish, method=method, cover=cover, unseen=unseen,
                   start_cells=start_cells, say=say)
    rng = np.random.default_rng(seed)
    t_setup = time.monotonic() - t0

    warm_routes = None
    if warm_start is not None and len(inst.cover):
        warm_routes = _warm_routes(warm_start, ids, inst.cover.rects, area)
    states, near = first_plan(inst, n, alpha, warm_routes)
    first = objective([s.cost for s in states], alpha)[0]
    say(f"first plan after {time.monotonic() - t0:.1f} s: objective {first:.1f}")

    reserve_s = _reserve(inst.targets) + shaping_reserve_s(model, n) + separation_reserve_s(sep.separation_m, n)
    end = None if time_limit_s is None else t0 + max(time_limit_s - reserve_s, 0.0)
    # the set search gets its share of what is left; the point search after pruning the rest
    now = time.monotonic()
    set_stop = _stop(None if iterations is None else int(round(iterations * share)),
                     None if end is None else now + (end - now) * share)
    progress = _Progress(t0, say)
    res = search_sets(inst, states, near, method=method, share=share, alpha=alpha, rng=rng, stop=set_stop,
                      on_best=progress)
    node_routes = [inst.route_graph.choose(vi, list(res.routes[vi])) for vi in range(n)]
    iters, evals, imps = res.iterations, res.evaluations, res.improvements
    if method == "tabu" and len(inst.cover):
        node_routes, extra = refine_points(PointSearch(inst=inst, starts=start_xy, node_routes=node_routes,
                                                       alpha=alpha, rng=rng, iterations=iterations, deadline=end,
                                                       say=say, on_best=progress))
        iters += extra.iterations
        evals += extra.evaluations
        imps += extra.improvements

    vehicles = polylines(inst, start_xy, ids, node_routes, finish)
    # The taut polylines become the paths the vehicle model drives, before the check, so that
    # the check judges what the vehicles will drive.
    vehicles, undrivable = drive_paths(area, vehicles, model, sensor_range_m)
    shaped, sep_report, sep_stats = _timed(area, vehicles, model, sep, t0, time_limit_s, asked_range_m, alpha)
    vehicles = shaped.vehicles

    elapsed = time.monotonic() - t0
    targets, unreachable = inst.targets, inst.unreachable_cells
    stats = PlanStats(sets=len(inst.cover), elapsed_s=round(elapsed, 3), iterations=iters, seed=seed, method=method,
                      cover=inst.cover.kind, candidates=inst.cand.n_set_points, evaluations=evals,
                      improvements=imps, setup_s=round(t_setup, 3), target_cells=int(targets.sum()),
                      unreachable_cells=unreachable, grid=area.shape, resolution_m=area.resolution,
                      extra=sep_stats)
    the_plan = dataclasses.replace(shaped, stats=stats)
    report = _checked(area, vehicles, model, sensor_range_m, targets, unreachable, undrivable, sep_report)
    if not report.ok:
        log.error("plan failed its own check: %s", report.summary())
    obj = objective([vp.length_m for vp in vehicles], alpha)[0]
    return PlanResult(the_plan, obj, report, inst.cover, area, targets, stats)
