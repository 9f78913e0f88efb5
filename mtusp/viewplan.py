"""The default method's stages (views): lattice viewpoints, a detour-weighted cover, the coverage-aware search.

The set-up (:func:`mtusp.viewsetup.prepare_views`, on merged cells when the map is too large for the
budget, or a replan's ``reuse``), the first routes and the search (:mod:`mtusp.viewsearch`), the taut
polylines: :class:`ViewsStages` runs them as the pipeline's stages (:mod:`mtusp.pipeline`). Every
decision the deadline makes is recorded in the stats (:mod:`mtusp.viewreplay`); a ``replay`` takes
such a record as explicit bounds instead.
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np

from mtusp.area import Area
from mtusp.budget import Progress, cuts, stop_at
from mtusp.carsites import sites_for
from mtusp.document import Plan, VehiclePlan
from mtusp.grid import reachable_mask
from mtusp.maps import coarsen
from mtusp.objective import objective
from mtusp.params import start_cells as checked_cells
from mtusp.pipeline import Record, Request, Searched, SetUp, targets_of
from mtusp.taut import build_polyline
from mtusp.variants import Finish
from mtusp.viewreplay import STATS_KEY as REPLAY_KEY, ViewReplay
from mtusp.viewsearch import SearchConfig, first_routes, search as view_search
from mtusp.viewsetup import ViewInstance, coarse_factor, coarse_mask, prepare_views, problem

log = logging.getLogger(__name__)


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


class ViewsStages:
    """The pipeline's stages for the method views (one object per plan: it keeps what a stage hands the next)."""

    def set_up(self, req: Request) -> SetUp:
        area, cells, unseen, reuse, replay = req.area, req.start_cells, req.unseen, req.reuse, req.replay
        seen_range_m = req.params.seen_range_m
        if reuse is not None and not reuse.fits(area, req.starts, seen_range_m, req.params.vehicle):
            log.info("the instance given for reuse does not fit this request; setting up afresh")
            reuse = None
        if reuse is not None:
            area = reuse.area
        else:
            factor = coarse_factor(int(area.free.sum()), req.params.time_limit_s) if replay is None else replay.coarsen
            if factor > 1:
                area = _coarse_area(area, req.starts, factor, req.say)
        if area is not req.area:  # planned on coarser cells: the starts and the unseen mask follow
            cells = checked_cells(area, req.starts)
            if unseen is not None:
                unseen = coarse_mask(np.asarray(unseen, dtype=bool), req.area, area)
        now = reachable_mask(area, cells)  # what these vehicles reach (a replan's survivors may reach less)
        targets, unreachable = targets_of(area, now, unseen, req.say)
        self.inst = reuse if reuse is not None else self._views(req, area, now, targets)
        self.prob, self.paths = problem(self.inst, cells, req.starts, targets=targets, alpha=req.params.alpha,
                                        finish_at_start=(req.params.finish == Finish.START),
                                        head_starts_m=req.params.head_starts_m)
        return SetUp(area=area, targets=targets, unreachable_cells=unreachable)

    def _views(self, req: Request, area: Area, reach: np.ndarray, targets: np.ndarray) -> ViewInstance:
        """The candidate viewpoints, their views and distances, by the set-up's deadline."""
        replay = req.replay
        deadline = req.budget.setup_deadline(req.budget.end(req.reserve_s(targets)))
        hubs = req.budget.hubs() if replay is None else replay.hubs
        inst = prepare_views(area, reach, req.params.seen_range_m, deadline=deadline, source=req.area, hubs=hubs,
                             view_limit=None if replay is None else replay.view_limit,
                             car=sites_for(area, reach, req.params.vehicle))
        req.say(f"{inst.table.n} candidate viewpoints (lattice stride {inst.table.stride}; per level "
                f"{list(inst.table.levels)}), {inst.graph.n} free cells, set up in {inst.setup_s:.1f} s")
        return inst

    def construct(self, req: Request, setup: SetUp) -> float:
        p = req.params
        self.rng = np.random.default_rng(p.seed)
        warm = None
        if req.warm_start is not None:
            warm = _warm_views(req.warm_start, req.ids, self.inst.table.cells, setup.area)
        self.first = first_routes(self.prob, self.rng, warm)
        lengths = list(self.first.lengths)
        req.say(f"first plan after {req.budget.took_s():.1f} s: objective {objective(lengths, p.alpha)[0]:.1f}")
        if p.time_limit_s is None:
            return req.reserve_s(setup.targets)
        # kept back for polylines, driven paths and the check: now the stops are known
        stops = sum(len(r) for r in self.first.routes)
        return req.budget.views_reserve_s(setup.targets, p.vehicle, req.n, p.separation_m, stops, float(sum(lengths)))

    def search(self, req: Request, setup: SetUp, end: float | None, progress: Progress) -> Searched:
        self.hard = _HardStop(end, None if req.replay is None else req.replay.local_checks)
        self.res = view_search(self.prob, self.first, rng=self.rng, stop=stop_at(req.params.iterations, end),
                               on_best=progress, hard_stop=self.hard, config=SearchConfig())
        return Searched(iterations=self.res.iterations, evaluations=self.res.moves,
                        improvements=self.res.improvements)

    def polylines(self, req: Request, setup: SetUp) -> tuple[VehiclePlan, ...]:
        k, vehicles = self.inst.table.n, []
        for vi, start in enumerate(req.starts):
            fin = (start, k + vi) if req.params.finish == Finish.START else None
            wps, marks = build_polyline(setup.area, self.paths, start, k + vi, list(self.res.routes[vi]), fin,
                                        legs=self.inst.legs)
            vehicles.append(VehiclePlan(id=req.ids[vi], waypoints=wps, surveillance=marks))
        return tuple(vehicles)

    def record(self, req: Request, setup: SetUp, searched: Searched) -> Record:
        inst = self.inst
        merged = int(round(setup.area.resolution / req.area.resolution))
        replay = ViewReplay(coarsen=merged, hubs=inst.hubs, view_limit=inst.view_limit, local_checks=self.hard.fired)
        cut = cuts(complete_setup=inst.table.complete, candidates=inst.table.n, iterations=searched.iterations,
                   merged=merged)
        return Record(sets=0, cover_kind="lattice", candidates=inst.table.n, extra={REPLAY_KEY: replay.to_json()},
                      cover=None, reuse=inst, cut=cut)
