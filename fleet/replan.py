"""Planning requests of the fleet loop: the first plan and every replan.

A replan gives the planner what is still unseen, the survivors and where
each stands now, and the current plan as a warm start. Starts are snapped
to the nearest free cell centre when a reported position falls in an
obstacle cell (GNSS noise at a wall); the first plan's starts are checked first
(:func:`checked_starts`): a rover outside the map, or on an obstacle farther than
:func:`start_allowance_m` from free space, is refused and no rover is started.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from mtusp.document import Plan
from mtusp.params import PlanParams

if TYPE_CHECKING:  # the planner's types, not loaded with the fleet's request types
    from mtusp.area import Area
    from mtusp.cover import Rect
    from mtusp.result import PlanResult
    from mtusp.vehicle import VehicleModel
    from mtusp.viewreplay import ViewReplay
    from mtusp.visibility import VerificationReport

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class PlanRequest:
    """What the coordinator asks the planner for: who, from where, with which parameters (range, alpha,
    budget, seed, vehicle model, separation: :class:`mtusp.params.PlanParams`), what is left to see."""

    vehicle_ids: tuple[str, ...]
    starts_m: tuple[tuple[float, float], ...]  # map frame, one per vehicle
    params: PlanParams
    unseen: np.ndarray | None = None
    warm_start: Plan | None = None
    warm_start_version: int | None = None
    blocked_m: tuple[tuple[float, float, float], ...] = ()
    """Discs (x, y, radius) planned around as obstacles: where lost rovers stand (fleet.livesep)."""


@dataclass(frozen=True, kw_only=True)
class PlanOutcome:
    """The planner's answer to ``request``, how long it took, and what it actually ran with."""

    plan: Plan
    report: VerificationReport | None  # None: a plan made elsewhere (:func:`given_plan`)
    wall_s: float
    cover: tuple[Rect, ...] | None
    """The cover's rectangles (none for the method views, which plans on viewpoints); None: a plan made elsewhere."""
    request: PlanRequest
    snapped_starts_m: tuple[tuple[float, float], ...]  # the starts as planned from (snapped into free cells)
    warm_started: bool  # False if there was no warm start, or it failed and the plan was made cold
    iterations: int


def snap_start(area: Area, x_m: float, y_m: float) -> tuple[float, float]:
    """(x, y) if it lies in a free cell, else the centre of the nearest free cell."""
    try:
        r, c = area.cell_of(x_m, y_m)
        if area.free[r, c]:
            return float(x_m), float(y_m)
    except ValueError:
        pass
    rr, cc = np.nonzero(area.free)
    if len(rr) == 0:
        raise ValueError("the map has no free cell")
    xs, ys = area.cell_center(rr, cc)
    k = int(np.argmin((xs - x_m) ** 2 + (ys - y_m) ** 2))
    log.info("start (%.2f, %.2f) is not in free space; snapped to (%.2f, %.2f)", x_m, y_m, xs[k], ys[k])
    return float(xs[k]), float(ys[k])


def start_allowance_m(area: Area, vehicle: VehicleModel | None = None) -> float:
    """How far into blocked cells a first start may stand and still be snapped to free space: two
    waypoint radii (the GNSS/EKF error a waypoint is reached within) and at least one cell."""
    from mtusp.vehicle import VehicleModel, waypoint_radius_m

    return max(2.0 * waypoint_radius_m(vehicle or VehicleModel()), float(area.resolution))


def checked_starts(area: Area, positions: dict[str, tuple[float, float]],
                   allowance_m: float) -> dict[str, tuple[float, float]]:
    """The first plan's starts: each position if free, snapped if on an obstacle but within
    ``allowance_m`` of free space; raises :class:`~fleet.errors.StartRefused` naming every rover
    outside the map or deeper on an obstacle (no rover is started then)."""
    from fleet.errors import StartRefused
    from mtusp.approach import Placement, describe_placement, placement

    starts, refused = {}, []
    for v, (x, y) in positions.items():
        where = placement(area, x, y)
        if where is Placement.OBSTACLE:
            sx, sy = snap_start(area, x, y)
            if np.hypot(sx - x, sy - y) <= allowance_m:
                starts[v] = (sx, sy)
                continue
        elif where is Placement.FREE:
            starts[v] = (float(x), float(y))
            continue
        refused.append(f"{v} stands {describe_placement(area, x, y)}")
    if refused:
        raise StartRefused("refused to start: " + "; ".join(refused) + f" (more than {allowance_m:g} m from free "
                           "space); no rover was sent off", tuple(v for v in positions if v not in starts))
    return starts


_REUSE: dict = {}  # the last plan's set-up per map (id of the area -> (area, PlanResult.reuse))


def run_planner(area: Area, params: PlanParams, *, vehicle_ids: Sequence[str], starts_m, unseen=None,
                warm_start: Plan | None = None, replay: ViewReplay | None = None) -> PlanResult:
    """The fleet's one call of the planner (a replan, or a logged request planned again) with ``params``
    (the vehicle model every path is shaped and checked for, the separation the survivors keep among
    themselves...); ``replay``: a logged plan's deadline decisions, planning it again.
    A replan on the same map reuses the first plan's set-up (candidates, views, distances)."""
    from mtusp.planner import plan_with

    cached = _REUSE.get(id(area))
    reuse = cached[1] if cached is not None and cached[0] is area else None
    res = plan_with(area, [tuple(s) for s in starts_m], params, vehicle_ids=list(vehicle_ids), unseen=unseen,
                    warm_start=warm_start, reuse=reuse, replay=replay)
    if res.reuse is not None:
        _REUSE.clear()  # one map at a time
        _REUSE[id(area)] = (area, res.reuse)
    return res


def lost_rover_disc_m(body_radius_m: float, separation_m: float, margin_m: float,
                      vehicle: VehicleModel | None = None) -> float:
    """The radius of the disc around a lost rover's last position that the survivors' CENTRES keep out
    of in a replan: its body and a margin (its position is known only so well), the separation, the
    survivor's own body, and the waypoint radius a rover cuts a corner by. :func:`blocked_area` blocks
    every cell whose square the disc touches and the shaped paths run through free cells only, so
    every point of a replanned path keeps this far from the lost rover's centre."""
    from mtusp.vehicle import VehicleModel, waypoint_radius_m

    return 2.0 * body_radius_m + margin_m + separation_m + waypoint_radius_m(vehicle or VehicleModel())


_BLOCKED: dict = {}  # (id of the area, discs) -> (area, the area with them blocked): a replan reuses its set-up


def blocked_area(area: Area, discs) -> Area:
    """``area`` with every cell that a disc (x, y, radius) of ``discs`` touches blocked (``area`` itself
    when there is none): a lost rover's body, with a margin, as an obstacle of a replan."""
    discs = tuple((float(x), float(y), float(r)) for x, y, r in discs)
    if not discs:
        return area
    key = (id(area), discs)
    if key in _BLOCKED and _BLOCKED[key][0] is area:
        return _BLOCKED[key][1]
    from mtusp.area import Area

    rows, cols = np.indices(area.shape)
    xs, ys = area.cell_center(rows, cols)
    half = area.resolution / 2.0
    free = area.free.copy()
    for x, y, r in discs:  # the distance from the disc's centre to each cell's square
        dx = np.maximum(np.abs(xs - x) - half, 0.0)
        dy = np.maximum(np.abs(ys - y) - half, 0.0)
        free &= np.hypot(dx, dy) >= r
    _BLOCKED.clear()  # the newest set of lost rovers only
    _BLOCKED[key] = (area, Area(free, resolution=area.resolution, origin=area.origin, name=area.name))
    return _BLOCKED[key][1]


class PlannerWarmUp:
    """The planner's compiled kernels loaded in a thread (:func:`mtusp.warmup.warm_up`) while the
    fleet comes up, so that the first plan's ``plan_seconds`` is not spent loading them;
    :meth:`wait` before planning (it returns at once when the warm-up is done, or failed)."""

    def __init__(self) -> None:
        self.took_s: float | None = None
        self._thread = threading.Thread(target=self._run, name="planner-warm-up", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from mtusp.warmup import warm_up

        try:
            self.took_s = warm_up()
        except Exception as exc:  # the first plan then loads them itself
            log.warning("planner warm-up failed (%s: %s)", type(exc).__name__, exc)

    def wait(self, timeout_s: float = 30.0) -> None:
        self._thread.join(timeout_s)


def make_plan(area: Area, request: PlanRequest) -> PlanOutcome:
    """Run the planner for ``request`` (around its ``blocked_m`` discs); a failing warm start is retried cold."""
    area = blocked_area(area, request.blocked_m)
    unseen = request.unseen if request.unseen is None or not request.blocked_m else request.unseen & area.free
    starts = tuple(snap_start(area, x, y) for x, y in request.starts_m)
    settings = dict(vehicle_ids=request.vehicle_ids, starts_m=starts, unseen=unseen)
    t0 = time.perf_counter()
    warm = request.warm_start
    try:
        res = run_planner(area, request.params, warm_start=warm, **settings)
    except (ValueError, LookupError) as exc:
        if request.warm_start is None:
            raise
        log.warning("warm-started plan failed (%s); planning cold", exc)
        warm = None
        res = run_planner(area, request.params, warm_start=None, **settings)
    return PlanOutcome(plan=res.plan, report=res.report, wall_s=time.perf_counter() - t0, cover=res.cover_rects,
                       request=request, snapped_starts_m=starts, warm_started=warm is not None,
                       iterations=int(res.stats.iterations))


def given_plan(plan: Plan, request: PlanRequest) -> PlanOutcome:
    """A plan made elsewhere as the answer to ``request`` (its vehicles must be the request's)."""
    ids = tuple(v.id for v in plan.vehicles)
    if set(ids) != set(request.vehicle_ids):
        raise ValueError(f"the given plan is for {', '.join(ids)}, the fleet up is {', '.join(request.vehicle_ids)}")
    return PlanOutcome(plan=plan, report=None, wall_s=0.0, cover=None, request=request,
                       snapped_starts_m=request.starts_m, warm_started=False, iterations=0)


def routes_plan(assignments, *, sensor_range_m: float, alpha: float, vehicle: VehicleModel, seed: int,
                method: str) -> Plan:
    """The plan document of the routes the rovers hold (``assignments``: vehicle -> its
    :class:`fleet.records.Assignment`), made by no planner (``method``: how, e.g. ``back_off``, a
    one-rover route of :mod:`fleet.livesep`)."""
    from mtusp.document import Plan, PlanStats, VehiclePlan

    return Plan(vehicles=tuple(VehiclePlan(id=v, waypoints=a.waypoints_xy, surveillance=a.surveillance)
                               for v, a in assignments.items()), sensor_range_m=sensor_range_m,
                alpha=alpha, vehicle=vehicle,
                stats=PlanStats(sets=0, elapsed_s=0.0, iterations=0, seed=seed, method=method))
