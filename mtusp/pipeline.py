"""The one planner pipeline: set-up -> construct -> search -> shape -> check, for every method.

A method is its :class:`Stages` (:mod:`mtusp.setsplan` for tabu and paper, :mod:`mtusp.viewplan` for
views): its set-up (what it plans on), its construction (a first plan), its search and its polylines.
What comes after is the same for every method and written here once: the polylines shaped into the
paths the vehicle drives (:mod:`mtusp.drivable`), timed and deconflicted (:mod:`mtusp.timedstage`),
the plan's own check (coverage and segments, the driven paths, the separation), its stats, and
what the deadline cut. :class:`Request` is what every stage reads: the inputs, checked once.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from mtusp.area import Area
from mtusp.budget import Budget, Progress
from mtusp.cover import Cover
from mtusp.document import Plan, PlanStats, VehiclePlan
from mtusp.drivable import check_driven, with_driven
from mtusp.drivestage import drive_within
from mtusp.params import PlanParams
from mtusp.result import PlanResult
from mtusp.separation import SeparationReport, Window, with_separation
from mtusp.timedstage import Separation, separation_job, timed_and_separated
from mtusp.viewreplay import ViewReplay
from mtusp.viewsetup import ViewInstance
from mtusp.visibility import verify

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class Request:
    """One plan's inputs, checked: the map as given, the starts (map frame, metres) and their cells,
    the vehicle ids, the parameters, and a replan's state (what is still ``unseen``, the ``warm_start``
    plan, the set-up to ``reuse``, a logged plan's deadline decisions to ``replay``)."""

    area: Area
    starts: tuple[tuple[float, float], ...]
    start_cells: list[tuple[int, int]]
    ids: list[str]
    params: PlanParams
    budget: Budget
    say: Callable[[str], None]
    unseen: np.ndarray | None = None
    warm_start: Plan | None = None
    reuse: ViewInstance | None = None
    replay: ViewReplay | None = None

    @property
    def n(self) -> int:
        return len(self.starts)

    @property
    def separation(self) -> Separation:
        p = self.params
        return Separation(separation_m=None if p.separation_m is None else float(p.separation_m),
                          window=Window(tolerance=float(p.separation_tolerance)))

    def reserve_s(self, targets: np.ndarray) -> float:
        """Seconds kept back from the search for what follows it (:meth:`Budget.reserve_s`)."""
        return Budget.reserve_s(targets, self.params.vehicle, self.n, self.params.separation_m)


@dataclass(frozen=True, kw_only=True)
class SetUp:
    """What a method's set-up gives the stages after it: the area planned on (the map as given, or on
    merged cells), the cells to see, and how many free cells no vehicle reaches."""

    area: Area
    targets: np.ndarray
    unreachable_cells: int


@dataclass(frozen=True, kw_only=True)
class Searched:
    """What a method's search did (summed over its searches)."""

    iterations: int
    evaluations: int
    improvements: int


@dataclass(frozen=True, kw_only=True)
class Record:
    """What a method writes of itself into the plan's stats and result."""

    sets: int
    cover_kind: str
    candidates: int
    extra: dict
    cover: Cover | None = None
    reuse: ViewInstance | None = None
    cut: tuple[str, ...] = ()


class Stages(Protocol):
    """One method's stages; :func:`run` calls them in this order, once each."""

    def set_up(self, req: Request) -> SetUp:
        """What the method plans on (the targets among it)."""

    def construct(self, req: Request, setup: SetUp) -> float:
        """The first plan; the seconds then kept back from the search for the stages after it."""

    def search(self, req: Request, setup: SetUp, end: float | None, progress: Progress) -> Searched:
        """Improve the first plan until ``end`` (a ``time.monotonic()`` value) or the iteration bound."""

    def polylines(self, req: Request, setup: SetUp) -> tuple[VehiclePlan, ...]:
        """Each vehicle's route as the taut polyline through its stops."""

    def record(self, req: Request, setup: SetUp, searched: Searched) -> Record:
        """What the method writes into the stats and the result."""


def run(stages: Stages, req: Request) -> PlanResult:
    """Plan ``req`` with a method's ``stages``; the shaping, timing and check are the same for all."""
    budget, params = req.budget, req.params
    setup = stages.set_up(req)
    setup_s = time.monotonic() - budget.t0
    reserve_s = stages.construct(req, setup)
    searched = stages.search(req, setup, budget.end(reserve_s), Progress(budget.t0, req.say))
    t_search = time.monotonic()
    taut = stages.polylines(req, setup)
    t_poly = time.monotonic()
    # The taut polylines become the paths the vehicle model drives, before the check, so that
    # the check judges what the vehicles will drive.
    drove = drive_within(setup.area, taut, params.vehicle, params.seen_range_m, budget.deadline)
    driven, undrivable = drove.vehicles, drove.undrivable
    t_drive = time.monotonic()
    shaped, sep_report, sep_stats = _timed(setup.area, driven, req)
    rec = stages.record(req, setup, searched)
    stats = PlanStats(sets=rec.sets, elapsed_s=round(budget.took_s(), 3), iterations=searched.iterations,
                      seed=params.seed, method=str(params.method), cover=rec.cover_kind, candidates=rec.candidates,
                      evaluations=searched.evaluations, improvements=searched.improvements,
                      setup_s=round(setup_s, 3), target_cells=int(setup.targets.sum()),
                      unreachable_cells=setup.unreachable_cells, grid=setup.area.shape,
                      resolution_m=setup.area.resolution, extra={**rec.extra, **sep_stats})
    the_plan = dataclasses.replace(shaped, stats=stats)
    if params.keep_out:
        the_plan = dataclasses.replace(the_plan, keep_out=params.keep_out)
    report = _checked(setup, shaped.vehicles, params, undrivable, sep_report)
    log.info("after the search: polylines %.2f s, driven paths %.2f s, check %.2f s (reserved %.2f s)",
             t_poly - t_search, t_drive - t_poly, time.monotonic() - t_drive, reserve_s)
    if not report.ok:
        log.error("plan failed its own check: %s", report.summary())
    budget.say_if_late(rec.cut + drove.cut, req.say)
    return PlanResult(the_plan, report, rec.cover, setup.area, setup.targets, stats, reuse=rec.reuse)


def _timed(area: Area, vehicles: tuple[VehiclePlan, ...], req: Request
           ) -> tuple[Plan, SeparationReport | None, dict]:
    """The shaped routes as a plan, timed and (with a separation) deconflicted within the budget
    (:func:`mtusp.timedstage.timed_and_separated`)."""
    p = req.params
    shaped = Plan(vehicles=vehicles, sensor_range_m=float(p.sensor_range_m), alpha=float(p.alpha), vehicle=p.vehicle)
    job = separation_job(req.separation, req.budget.t0, p.time_limit_s, len(vehicles), shaped.total_m)
    return timed_and_separated(shaped, job, area)


def _checked(setup: SetUp, vehicles: tuple[VehiclePlan, ...], params: PlanParams, undrivable: dict,
             sep_report: SeparationReport | None):
    """The plan's own check: coverage and segments, the driven paths, the separation."""
    paths = {vp.id: vp.waypoints for vp in vehicles}
    report = verify(setup.area, paths, params.seen_range_m, setup.targets, setup.unreachable_cells)
    report = with_driven(report, check_driven(setup.area, paths, params.vehicle, undrivable,
                                              {vp.id: vp.reverse for vp in vehicles}))
    return with_separation(report, sep_report)


def targets_of(area: Area, reached: np.ndarray, unseen: np.ndarray | None,
               say: Callable[[str], None]) -> tuple[np.ndarray, int]:
    """The cells to see (free, still ``unseen`` when given, and ``reached`` by a vehicle) and how many
    of those wanted no vehicle reaches (said when any)."""
    wanted = area.free if unseen is None else (area.free & np.asarray(unseen, dtype=bool))
    targets = wanted & reached
    unreachable = int((wanted & ~reached).sum())
    if unreachable:
        log.warning("%d free cells cannot be reached by any vehicle; they are left out", unreachable)
        say(f"{unreachable} free cells are unreachable from every start and are left out")
    return targets, unreachable
