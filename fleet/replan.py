"""Planning requests of the fleet loop: the first plan and every replan.

A replan gives the planner what is still unseen, the survivors and where
each stands now, and the current plan as a warm start. Starts are snapped
to the nearest free cell centre when a reported position falls in an
obstacle cell (GNSS noise at a wall).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlanRequest:
    """What the coordinator asks the planner for."""

    vehicle_ids: tuple[str, ...]
    starts_xy: tuple[tuple[float, float], ...]
    sensor_range_m: float
    alpha: float
    seconds: float
    seed: int
    finish: str = "free"
    unseen: np.ndarray | None = None
    warm_start: object | None = None
    warm_start_version: int | None = None


@dataclass(frozen=True)
class PlanOutcome:
    """The planner's answer and how long it took (wall seconds)."""

    plan: object
    report: object
    seconds: float
    cover: object = None
    used: dict | None = None  # the planner's keyword arguments as it ran (warm_start None if dropped)
    iterations: int = 0
    request: PlanRequest | None = None


def snap_start(area, x_m: float, y_m: float) -> tuple[float, float]:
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


def make_plan(area, request: PlanRequest) -> PlanOutcome:
    """Run the planner for ``request``; a failing warm start is retried cold."""
    import mtusp

    starts = [snap_start(area, x, y) for x, y in request.starts_xy]
    kwargs = dict(starts=starts, sensor_range=request.sensor_range_m, alpha=request.alpha,
                  finish=request.finish, seconds=request.seconds, seed=request.seed,
                  vehicle_ids=list(request.vehicle_ids), unseen=request.unseen)
    t0 = time.perf_counter()
    warm = request.warm_start
    try:
        res = mtusp.plan(area, warm_start=warm, **kwargs)
    except (ValueError, LookupError) as exc:
        if request.warm_start is None:
            raise
        log.warning("warm-started plan failed (%s); planning cold", exc)
        warm = None
        res = mtusp.plan(area, warm_start=None, **kwargs)
    return PlanOutcome(res.plan, res.report, time.perf_counter() - t0, res.cover, dict(kwargs, warm_start=warm),
                       int(res.stats.iterations), request)
