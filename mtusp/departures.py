"""Ways out of a depot: a first leg that would drive over another rover's parking place gets a bend.

Rovers parked side by side (1 m apart, 0.3 m radius) often have taut first legs that leave
diagonally across a neighbour's place. Waiting cannot separate two rovers that each drive over
where the other stands, nor a rover from an idle one (no route) parked by its way out. So before
the deconfliction (:mod:`mtusp.deconflict`), each skid rover whose first leg passes closer than
``2 r + separation`` to another rover's start gets one waypoint inserted: the start is left
towards a point 0.5-2 m away (16 directions) from which the old first waypoint is reached, both
new legs free by the grid rule (:func:`mtusp.visibility.segment_free`) and clear of every other
start; of those, the shortest detour. Surveillance points keep their indices into the new
waypoints. A car's paths (arcs of bounded curvature) are left as they are; so is a leg for which
no such bend exists (the deconfliction then reports the pair).
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from mtusp.area import Area
from mtusp.document import VehiclePlan
from mtusp.variants import Steering
from mtusp.vehicle import VehicleModel
from mtusp.visibility import segment_free

__all__ = ["clear_departures"]

log = logging.getLogger(__name__)

DIRECTIONS = 16
REACHES_M = (0.5, 1.0, 1.5, 2.0)


def _distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    length2 = float(d @ d)
    t = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ d / length2, 0.0, 1.0)
    return np.hypot(*(points - (a + t[:, None] * d)).T)


def _clear(points: np.ndarray, a: np.ndarray, b: np.ndarray, reach_m: float) -> bool:
    return not len(points) or bool(_distance_to_segment(points, a, b).min() >= reach_m)


def _bend(area: Area, start: np.ndarray, first: np.ndarray, others: np.ndarray, reach_m: float) -> np.ndarray | None:
    """The point to leave towards, or None when none keeps both legs free and clear of ``others``."""
    best, best_len = None, math.inf
    for r in REACHES_M:
        for k in range(DIRECTIONS):
            ang = 2 * math.pi * k / DIRECTIONS
            p = start + r * np.array([math.cos(ang), math.sin(ang)])
            length = r + float(np.hypot(*(first - p)))
            if length >= best_len or not (_clear(others, start, p, reach_m) and _clear(others, p, first, reach_m)):
                continue
            try:
                if segment_free(area, tuple(start), tuple(p)) and segment_free(area, tuple(p), tuple(first)):
                    best, best_len = p, length
            except ValueError:  # outside the map
                continue
    return best


def clear_departures(area: Area, vehicles: tuple[VehiclePlan, ...], model: VehicleModel,
                     separation_m: float) -> tuple[VehiclePlan, ...]:
    """``vehicles`` with a bend in each skid rover's first leg that would pass over another's start."""
    if model.steering != Steering.SKID:
        return vehicles
    reach = 2 * model.robot_radius_m + separation_m
    starts = np.array([vp.waypoints[0] for vp in vehicles], dtype=float)
    out = []
    for k, vp in enumerate(vehicles):
        others = np.delete(starts, k, axis=0)
        wps = vp.waypoints
        if len(wps) < 2 or vp.reverse or _clear(others, wps[0], wps[1], reach):
            out.append(vp)
            continue
        p = _bend(area, wps[0], wps[1], others, reach)
        if p is None:
            log.info("%s: no way out of its start clear of the others' places", vp.id)
            out.append(vp)
            continue
        new = np.vstack([wps[:1], p[None, :], wps[1:]])
        surveillance = tuple(i + 1 if i >= 1 else i for i in vp.surveillance)
        out.append(dataclasses.replace(vp, waypoints=new, surveillance=surveillance, times_s=None, holds_s=None))
    return tuple(out)
