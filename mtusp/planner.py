"""``plan()``: one plan of minimum-time surveillance, through the one pipeline (:mod:`mtusp.pipeline`).

:func:`plan` is the library's call (its keywords are :class:`~mtusp.params.PlanParams`' knobs);
:func:`plan_with` takes the parameters object the command line, the scenario and the fleet build.
Both check the inputs once (:class:`~mtusp.params.PlanParams` when it is built, the map-dependent
rules and the starts here) and run the method's stages: :mod:`mtusp.viewplan` (views, the default),
:mod:`mtusp.setsplan` (tabu, paper).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from mtusp.area import Area
from mtusp.budget import Budget
from mtusp.document import Plan
from mtusp.errors import PlanInputError
from mtusp.params import PlanParams, check_unseen, start_cells
from mtusp.pipeline import Request, Stages, run
from mtusp.result import PlanResult
from mtusp.setsplan import Instance, prepare  # noqa: F401  (tests and tools import them from here)
from mtusp.setsplan import SetsStages
from mtusp.variants import CoverKind, Method
from mtusp.vehicle import VehicleModel
from mtusp.viewplan import ViewsStages
from mtusp.viewreplay import ViewReplay
from mtusp.viewsetup import ViewInstance

METHODS = tuple(m.value for m in Method)
COVERS = tuple(c.value for c in CoverKind)


def stages_for(method: Method) -> Stages:
    """A fresh set of the method's stages (they keep what one stage hands the next)."""
    return ViewsStages() if method is Method.VIEWS else SetsStages()


def plan(area: Area, starts: Sequence[Sequence[float]], sensor_range_m: float, *, alpha: float = PlanParams.alpha,
         finish: str = PlanParams.finish, time_limit_s: float | None = PlanParams.time_limit_s,
         iterations: int | None = PlanParams.iterations, seed: int = PlanParams.seed,
         method: str = PlanParams.method, cover: str = PlanParams.cover, vehicle_ids: Sequence[str] | None = None,
         unseen: np.ndarray | None = None, warm_start: Plan | None = None,
         on_progress: Callable[[str], None] | None = None, set_search_share: float = PlanParams.set_search_share,
         vehicle: VehicleModel | None = None, reuse: ViewInstance | None = None,
         replay: ViewReplay | None = None, started: float | None = None,
         separation_m: float | None = PlanParams.separation_m,
         separation_tolerance: float = PlanParams.separation_tolerance) -> PlanResult:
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
    params = PlanParams(sensor_range_m=sensor_range_m, alpha=alpha, finish=finish, method=method, cover=cover,
                        time_limit_s=time_limit_s, iterations=iterations, seed=seed, set_search_share=set_search_share,
                        vehicle=PlanParams.vehicle if vehicle is None else vehicle, separation_m=separation_m,
                        separation_tolerance=separation_tolerance)
    return plan_with(area, starts, params, vehicle_ids=vehicle_ids, unseen=unseen, warm_start=warm_start,
                     on_progress=on_progress, reuse=reuse, replay=replay, started=started)


def plan_with(area: Area, starts: Sequence[Sequence[float]], params: PlanParams, **given) -> PlanResult:
    """Plan ``area`` with ``params`` (the other keywords are :func:`request`'s, as :func:`plan` describes them)."""
    return run_request(request(area, starts, params, **given))


def request(area: Area, starts: Sequence[Sequence[float]], params: PlanParams, *,
            vehicle_ids: Sequence[str] | None = None, unseen: np.ndarray | None = None,
            warm_start: Plan | None = None, on_progress: Callable[[str], None] | None = None,
            reuse: ViewInstance | None = None, replay: ViewReplay | None = None,
            started: float | None = None) -> Request:
    """One plan's inputs, checked once (the starts, the rules that need the map; the budget starts
    now, or at ``started``): what :func:`run_request` plans."""
    budget = Budget.started(params.time_limit_s, started)
    say = on_progress or (lambda msg: None)
    if not isinstance(params, PlanParams):
        raise PlanInputError(f"params must be a PlanParams, not {type(params).__name__}")
    cells = start_cells(area, starts)
    params = params.fitted(area, say)
    if replay is not None and (params.method is not Method.VIEWS or not isinstance(replay, ViewReplay)):
        raise PlanInputError(f"replay = {replay!r} needs method 'views' and a ViewReplay (method {params.method!r})")
    check_unseen(area, unseen)
    return Request(area=area, starts=tuple((float(s[0]), float(s[1])) for s in starts), start_cells=cells,
                   ids=_vehicle_ids(vehicle_ids, len(cells)), params=params, budget=budget, say=say, unseen=unseen,
                   warm_start=warm_start, reuse=reuse, replay=replay)


def run_request(req: Request) -> PlanResult:
    """Plan a checked request with its method's stages (:func:`mtusp.pipeline.run`)."""
    return run(stages_for(req.params.method), req)


def _vehicle_ids(vehicle_ids: Sequence[str] | None, n: int) -> list[str]:
    ids = list(vehicle_ids) if vehicle_ids is not None else [f"ugv{k + 1}" for k in range(n)]
    if len(ids) != n or len(set(ids)) != n:
        raise PlanInputError(f"need {n} distinct vehicle ids, got {ids}")
    return ids
