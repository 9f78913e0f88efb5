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
from mtusp.variants import Steering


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
        if model is not None and model.steering == Steering.CAR:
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


@dataclass(frozen=True)
class CarBlindSpot:
    """Cells a car cannot see on this plan: only the waypoint at the end of an undrivable leg sees them."""

    vehicle: str
    leg: tuple[int, int]
    waypoint_xy: tuple[float, float]
    cells: int
    box: tuple[float, float, float, float]       # xmin, xmax, ymin, ymax of those cells (metres)

    def describe(self, vehicle_model) -> str:
        x0, x1, y0, y1 = self.box
        how = ("forwards (it may not reverse: --no-reverse)" if not vehicle_model.can_reverse
               else "forwards or backwards")
        return (f"{self.cells} cells in x {x0:.1f}..{x1:.1f} m, y {y0:.1f}..{y1:.1f} m cannot be seen by this car: "
                f"only ({self.waypoint_xy[0]:.2f}, {self.waypoint_xy[1]:.2f}) sees them, and a car with turning "
                f"radius {vehicle_model.turn_radius_m:g} m cannot drive {how} from {self.vehicle}'s waypoint "
                f"{self.leg[0]} to it and on (no free path of that curvature: a dead end or a turn narrower "
                f"than {2 * vehicle_model.turn_radius_m:g} m)")


def car_blind_spots(area: Area, plan: Plan, report) -> tuple[CarBlindSpot, ...]:
    """For each undrivable leg of a car plan, the target cells only its end waypoint sees (none: other
    waypoints see them too, and the leg alone is the fault)."""
    from mtusp.grid import reachable_from_points
    from mtusp.visibility import seen_mask

    driven = getattr(report, "driven", None)
    legs = tuple(getattr(driven, "undrivable", ()))
    if not legs or plan.vehicle.steering != Steering.CAR:
        return ()
    reach = reachable_from_points(area, [tuple(v.waypoints[0]) for v in plan.vehicles])
    seen_range = plan.vehicle.seen_range_m(plan.sensor_range_m)
    by_id = {v.id: v for v in plan.vehicles}
    trapped = {(vid, b) for vid, _, b in legs}
    others = np.concatenate([np.delete(v.waypoints, [b for vid, b in trapped if vid == v.id], axis=0)
                             for v in plan.vehicles])
    seen_else = seen_mask(area, others, seen_range) if len(others) else np.zeros(area.shape, dtype=bool)
    out = []
    for vid, a, b in legs:
        p = by_id[vid].waypoints[b]
        only = seen_mask(area, p[None, :], seen_range) & reach & ~seen_else
        if not only.any():
            continue
        rr, cc = np.nonzero(only)
        xs, ys = area.cell_center(rr, cc)
        half = area.resolution / 2
        out.append(CarBlindSpot(vid, (int(a), int(b)), (float(p[0]), float(p[1])), int(only.sum()),
                                (float(xs.min() - half), float(xs.max() + half), float(ys.min() - half),
                                 float(ys.max() + half))))
    return tuple(out)


@dataclass(frozen=True)
class CarUnseeable:
    """Target cells that no place a car can reach and leave sees (:mod:`mtusp.carsites`), as one box of
    connected cells: how many, and their extent (xmin, xmax, ymin, ymax, metres)."""

    cells: int
    box: tuple[float, float, float, float]

    def describe(self, vehicle_model) -> str:
        x0, x1, y0, y1 = self.box
        how = "driving forward (it may not reverse: --no-reverse)" if not vehicle_model.can_reverse else \
            "forward or backing out once"
        return (f"{self.cells} cells in x {x0:.1f}..{x1:.1f} m, y {y0:.1f}..{y1:.1f} m are seen from no place a car "
                f"with turning radius {vehicle_model.turn_radius_m:g} m can reach and leave {how} (a dead end or "
                f"a pocket narrower than its turn)")


def car_unseeable(area: Area, targets: np.ndarray, reuse) -> tuple[CarUnseeable, ...]:
    """The ``targets`` no car site of the views set-up ``reuse`` (:class:`mtusp.viewsetup.ViewInstance`,
    planned on ``area``) sees, grouped into connected boxes, largest first; none for a skid rover's."""
    from scipy import ndimage

    car = getattr(reuse, "car", None)
    if car is None or reuse.table.n == 0:
        return ()
    table = reuse.table
    on_site = car.sites[table.cells[:, 0], table.cells[:, 1]]
    seen = table.dense[on_site].any(axis=0)
    blind = np.zeros(area.shape, dtype=bool)
    tc = table.target_cells[~seen]
    blind[tc[:, 0], tc[:, 1]] = True
    blind &= targets
    labels, count = ndimage.label(blind, structure=np.ones((3, 3), dtype=int))
    out = []
    half = area.resolution / 2
    for k in range(1, count + 1):
        rr, cc = np.nonzero(labels == k)
        xs, ys = area.cell_center(rr, cc)
        out.append(CarUnseeable(len(rr), (float(xs.min() - half), float(xs.max() + half),
                                          float(ys.min() - half), float(ys.max() + half))))
    return tuple(sorted(out, key=lambda u: -u.cells))
