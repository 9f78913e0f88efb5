"""One plan's parameters (:class:`PlanParams`): every planning knob and its default, declared once.

The command line (``mtusp plan``), the scenario and the coordinator's configuration (through
``fleet.replan.PlanRequest``) and the library (:func:`mtusp.plan`) all build a :class:`PlanParams`;
its values are checked when it is built (a bad one is one :class:`~mtusp.errors.PlanInputError` line).
:meth:`PlanParams.fitted`, :func:`start_cells` and :func:`check_unseen` are the checks that need the map too (a car's turning
circle, a range past the map's diagonal; the starts), run once per plan by the pipeline (:mod:`mtusp.pipeline`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from mtusp.area import Area
from mtusp.errors import PlanInputError
from mtusp.separation import TOLERANCE
from mtusp.variants import CoverKind, Finish, Method, Steering, parse
from mtusp.vehicle import VehicleModel
from mtusp.zones import KeepOut

log = logging.getLogger(__name__)

DEFAULT_TIME_LIMIT_S = 10.0  # the library's and the command line's budget
DEFAULT_SEED = 0             # the library's (mtusp.plan)
RUN_SEED = 1                 # the command line's and a fleet run's (CoordinatorConfig, scenarios)


@dataclass(frozen=True, kw_only=True)
class PlanParams:
    """What a plan is asked for, apart from the map, the starts and a replan's state.

    ``sensor_range_m``: metres (``math.inf``: walls alone limit sight). ``time_limit_s`` bounds the
    whole run, ``iterations`` the search (with ``seed``, reproducible; at least one of the two).
    ``method``/``cover``: :class:`~mtusp.variants.Method`, :class:`~mtusp.variants.CoverKind` (cover:
    the sets methods only). ``set_search_share``: the share of the time the default method's
    predecessor, ``tabu``, gives a search over the sets first (``paper``: all of it). ``vehicle``: what the
    paths are shaped and checked for (its clearance and view margin included). ``separation_m``: the gap
    kept between the bodies (None: routes only timed) within ``separation_tolerance``. ``keep_out``:
    the zones already burnt into the map, kept in the plan for the autopilot's fence (None: none).
    ``head_starts_m``: per vehicle (in the starts' order), metres counted on top of its route in the
    objective, what it has already spent of its range (a rover at low battery: ``fleet.battery``); the
    search balances route plus head start, so such a rover gets less to drive (None: none; the
    default method only).
    """

    sensor_range_m: float
    alpha: float = 1.0
    finish: Finish = Finish.FREE
    method: Method = Method.VIEWS
    cover: CoverKind = CoverKind.MAXIMAL
    time_limit_s: float | None = DEFAULT_TIME_LIMIT_S
    iterations: int | None = None
    seed: int = DEFAULT_SEED
    set_search_share: float = 0.0
    vehicle: VehicleModel = VehicleModel()
    separation_m: float | None = None
    separation_tolerance: float = TOLERANCE
    keep_out: KeepOut | None = None
    head_starts_m: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", parse(Method, self.method, "method"))
        object.__setattr__(self, "cover", parse(CoverKind, self.cover, "cover"))
        object.__setattr__(self, "finish", parse(Finish, self.finish, "finish"))
        if not (self.sensor_range_m > 0):
            raise PlanInputError(f"sensor range R = {self.sensor_range_m:g} must be positive (inf: walls alone "
                                 "limit sight)")
        if not (0.0 <= self.alpha <= 1.0):
            raise PlanInputError(f"alpha = {self.alpha:g} must be in [0, 1]")
        self._check_bounds()
        if self.time_limit_s is None and self.iterations is None:
            raise PlanInputError("give a time bound (time_limit_s) or an iteration bound, or the search never stops")
        if not isinstance(self.vehicle, VehicleModel):
            raise PlanInputError(f"vehicle must be a VehicleModel, not {type(self.vehicle).__name__}")
        if not 0.0 <= self.share <= 1.0:
            raise PlanInputError(f"set_search_share = {self.share:g} must be in [0, 1]")
        if self.separation_m is not None and not (math.isfinite(self.separation_m) and self.separation_m >= 0):
            raise PlanInputError(f"separation = {self.separation_m!r} m must be a finite number >= 0")
        if not 0.0 <= self.separation_tolerance < 1.0:
            raise PlanInputError(f"separation tolerance = {self.separation_tolerance!r} must be in [0, 1)")
        self.seen_range_m  # noqa: B018  (refused when the view margin leaves nothing of the range)
        self._check_head_starts()

    def _check_head_starts(self) -> None:
        if self.head_starts_m is None:
            return
        heads = tuple(float(h) for h in self.head_starts_m)
        if not all(math.isfinite(h) and h >= 0 for h in heads):
            raise PlanInputError(f"head starts {list(self.head_starts_m)} m must be finite numbers >= 0")
        if self.method is not Method.VIEWS:
            raise PlanInputError(f"head starts are the method views' (not {self.method.value})")
        object.__setattr__(self, "head_starts_m", heads)

    def _check_bounds(self) -> None:
        t = self.time_limit_s
        if t is not None and not (t > 0):
            raise PlanInputError(f"time limit = {t:g} s must be positive")
        if t is not None and not math.isfinite(t):
            raise PlanInputError(f"time limit = {t:g} s must be finite (give an iteration bound instead)")
        if self.iterations is not None and self.iterations < 0:
            raise PlanInputError(f"iterations = {self.iterations} must not be negative")

    @property
    def share(self) -> float:
        """The share of the search the sets get (``paper``: all of it)."""
        return 1.0 if self.method is Method.PAPER else float(self.set_search_share)

    @property
    def seen_range_m(self) -> float:
        """The range the views and the check use: the range asked less the vehicle's view margin
        (the plan keeps the range asked)."""
        return self.vehicle.seen_range_m(float(self.sensor_range_m))

    def fitted(self, area: Area, say: Callable[[str], None] = lambda msg: None) -> PlanParams:
        """These parameters for ``area``: a car's turning circle must fit the map (refused), and a
        range past the map's diagonal is unlimited (walls alone limit sight, said)."""
        x0, x1, y0, y1 = area.extent
        v = self.vehicle
        if v.steering == Steering.CAR and 2 * v.turn_radius_m > min(x1 - x0, y1 - y0):
            raise PlanInputError(f"turn radius {v.turn_radius_m:g} m: a car that turns on a "
                                 f"{2 * v.turn_radius_m:g} m circle cannot turn round in this "
                                 f"{x1 - x0:g} x {y1 - y0:g} m map")
        diagonal_m = math.hypot(x1 - x0, y1 - y0)
        if not (math.isfinite(self.sensor_range_m) and self.sensor_range_m >= diagonal_m):
            return self
        msg = (f"range {self.sensor_range_m:g} m reaches across the whole map ({diagonal_m:.1f} m): "
               "planning with walls alone limiting sight (sensor_range null in the plan)")
        log.info(msg)
        say(msg)
        return dataclasses.replace(self, sensor_range_m=math.inf)


def check_unseen(area: Area, unseen) -> None:
    """Refuse a replan's ``unseen`` mask (None: every free cell) that is not of the map's shape."""
    if unseen is not None and np.asarray(unseen).shape != area.shape:
        raise PlanInputError(f"unseen mask has shape {np.asarray(unseen).shape}, the map {area.shape}")


def start_cells(area: Area, starts: Sequence[Sequence[float]]) -> list[tuple[int, int]]:
    """The start cells (row, column) of the map-frame points ``starts``; raises :class:`PlanInputError`
    naming a start outside the map, in an obstacle or on its edge."""
    from mtusp.visibility import segment_free

    if len(starts) == 0:
        raise PlanInputError("no vehicle: give at least one start point")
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
        if not segment_free(area, (float(s[0]), float(s[1])), area.cell_center(r, c)):
            # on the edge or corner of an obstacle cell: the first leg would touch it
            raise PlanInputError(f"start {k + 1} ({s[0]:g}, {s[1]:g}) touches an obstacle (on the edge of a blocked "
                                 f"cell); move it inside the free cell row {r}, column {c}")
        cells.append((r, c))
    return cells

