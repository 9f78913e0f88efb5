"""Where a point stands on the map, and an approach path from a rover's position to its plan's start.

Pure computation on the plan's :class:`~mtusp.area.Area` (map frame, metres). The approach is
the planner's own shortest grid path (8-connected, no corner cutting: :mod:`mtusp.grid`) pulled
taut by line of sight (:mod:`mtusp.taut`), shaped for the vehicle (clearance; a car's arcs) and
checked as driven (:func:`mtusp.drivable.check_driven`), as every plan leg is.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from mtusp.area import Area
from mtusp.errors import PlanInputError
from mtusp.vehicle import VehicleModel

__all__ = ["Placement", "placement", "describe_placement", "approach_path"]


class Placement(enum.Enum):
    FREE = "free"
    OBSTACLE = "obstacle"
    OUTSIDE = "outside"


def placement(area: Area, x_m: float, y_m: float) -> Placement:
    """Whether (x, y) lies in a free cell of ``area``, on a blocked one, or outside the map."""
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        return Placement.OUTSIDE
    try:
        r, c = area.cell_of(x_m, y_m)
    except PlanInputError:
        return Placement.OUTSIDE
    return Placement.FREE if area.free[r, c] else Placement.OBSTACLE


def describe_placement(area: Area, x_m: float, y_m: float) -> str:
    """'' for a point in free space, else why it is not (for one-line refusals)."""
    where = placement(area, x_m, y_m)
    if where is Placement.FREE:
        return ""
    xmin, xmax, ymin, ymax = area.extent
    if where is Placement.OUTSIDE:
        dx = max(xmin - x_m, 0.0, x_m - xmax)
        dy = max(ymin - y_m, 0.0, y_m - ymax)
        return (f"outside the map (at ({x_m:.1f}, {y_m:.1f}) m, {math.hypot(dx, dy):.1f} m beyond its edge; "
                f"the map is [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m)")
    return f"on an obstacle (at ({x_m:.2f}, {y_m:.2f}) m, a blocked cell of the map)"


def approach_path(area: Area, from_xy: tuple[float, float], to_xy: tuple[float, float],
                  vehicle: VehicleModel | None = None) -> np.ndarray:
    """Waypoints from ``from_xy`` (first) to ``to_xy`` (last) through free space, drivable by
    ``vehicle``; raises :class:`PlanInputError` naming why there is none."""
    from mtusp.drivable import check_driven, shape_path
    from mtusp.grid import build_graph
    from mtusp.taut import taut_path

    # forward only: the approach goes in front of the mission, which carries no backward legs for it
    vehicle = dataclasses.replace(vehicle or VehicleModel(), can_reverse=False)
    for name, (x, y) in (("the rover", from_xy), ("the plan's start", to_xy)):
        why = describe_placement(area, x, y)
        if why:
            raise PlanInputError(f"no approach: {name} is {why}")
    try:
        pts = taut_path(area, build_graph(area.free, area.resolution), from_xy, to_xy)
    except ValueError:
        raise PlanInputError(f"no approach: the plan's start ({to_xy[0]:.2f}, {to_xy[1]:.2f}) m cannot be reached "
                             f"from ({from_xy[0]:.2f}, {from_xy[1]:.2f}) m through free space") from None
    wps = np.asarray(pts, dtype=float)
    if len(wps) >= 2:
        wps = shape_path(area, wps, (0, len(wps) - 1), vehicle).waypoints
    report = check_driven(area, {"approach": wps}, vehicle)
    if not report.ok:
        raise PlanInputError(f"no approach the vehicle can drive: {report.summary()}")
    return wps
