"""Where a plan fails its check, as places to draw: legs a car cannot drive, turns sharper than its
turning radius, legs through an obstacle, and the cells no waypoint sees.

Pure computation on the planning grid (the area the plan was checked on) and the plan; the
picture (:mod:`mtusp.app.plot`) draws them in red with the reason in its key.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtusp.area import Area
from mtusp.document import Plan
from mtusp.drivable import CURVATURE_TOLERANCE, curvature_per_m
from mtusp.swept import chords_free, padded_blocked


@dataclass(frozen=True)
class PlanFaults:
    """Segments are ((x0, y0), (x1, y1)) in the map frame, points (x, y); ``unseen`` a mask of the area
    the plan was checked on, whose extent (xmin, xmax, ymin, ymax) is ``unseen_extent``."""

    undrivable: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    sharp_turns: tuple[tuple[float, float], ...] = ()
    tightest_radius_m: float | None = None
    blocked: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    unseen: np.ndarray | None = None
    unseen_extent: tuple[float, float, float, float] | None = None

    @property
    def any(self) -> bool:
        return bool(self.undrivable or self.sharp_turns or self.blocked
                    or (self.unseen is not None and self.unseen.any()))


def _segment(w: np.ndarray, i: int, j: int) -> tuple[tuple[float, float], tuple[float, float]]:
    return (float(w[i, 0]), float(w[i, 1])), (float(w[j, 0]), float(w[j, 1]))


def plan_faults(area: Area, plan: Plan, report=None) -> PlanFaults:
    """The faults of ``plan`` on ``area`` (the grid it was planned and checked on). ``report`` (the
    plan's check, if at hand) gives the undrivable legs and whether any cell was left unseen."""
    from mtusp.grid import reachable_from_points
    from mtusp.visibility import seen_mask

    by_id = {v.id: v for v in plan.vehicles}
    driven = getattr(report, "driven", None)
    undrivable = tuple(_segment(by_id[vid].waypoints, a, b) for vid, a, b in getattr(driven, "undrivable", ())
                       if vid in by_id)
    blocked_grid = padded_blocked(area.free)
    sharp, blocked, tightest = [], [], None
    model = plan.vehicle
    for v in plan.vehicles:
        w = v.waypoints
        if len(w) < 2:
            continue
        u, r = area.to_grid(w[:, 0], w[:, 1])
        ok = chords_free(blocked_grid, np.stack([u, r], axis=1))
        blocked += [_segment(w, i, i + 1) for i in np.flatnonzero(~ok)]
        if model is not None and model.steering == "car":
            k = curvature_per_m(w, v.reverse)
            bad = np.flatnonzero(k > (1.0 + CURVATURE_TOLERANCE) / float(model.turn_radius_m))
            sharp += [(float(w[i + 1, 0]), float(w[i + 1, 1])) for i in bad]
            if len(bad):
                radius = float(1.0 / k[bad].max())
                tightest = radius if tightest is None else min(tightest, radius)
    unseen = None
    if report is None or getattr(report, "coverage", 1.0) < 1.0:
        points = np.concatenate([v.waypoints for v in plan.vehicles])
        reach = reachable_from_points(area, [tuple(v.waypoints[0]) for v in plan.vehicles])
        seen_range = plan.sensor_range_m if model is None else model.seen_range_m(plan.sensor_range_m)
        unseen = reach & ~seen_mask(area, points, seen_range)
    return PlanFaults(undrivable, tuple(sharp), tightest, tuple(blocked), unseen,
                      None if unseen is None else tuple(area.extent))
