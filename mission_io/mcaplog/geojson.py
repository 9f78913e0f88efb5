"""GeoJSON (WGS84, RFC 7946) of the map, the cover and the plan, for the log's Foxglove Map panel.

Map-frame rectangles become polygons through a :class:`~mission_io.geodesy.GeoFrame`.
The cell geometry is the planner's own: :meth:`mtusp.area.Area.cells_bounds` gives the
map-frame bounds of a block of cells (cover rectangles are :class:`mtusp.cover.Rect`), and
the routes come from the typed plan document (:class:`mtusp.document.Plan`).
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from mission_io.geodesy import GeoFrame
from mtusp.area import Area
from mtusp.cover import Rect
from mtusp.document import Plan

from .errors import LogArgumentTypeError


def _ring(frame: GeoFrame, x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    xs = np.array([x0, x1, x1, x0, x0])
    ys = np.array([y0, y0, y1, y1, y0])
    lat, lon, _ = frame.to_wgs84(xs, ys)
    return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat)]


def _check_area(area: object) -> Area:
    if not isinstance(area, Area):
        raise LogArgumentTypeError(f"area of type {type(area).__name__} not understood: an mtusp.area.Area expected")
    return area


def _blocked_rects(free: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Blocked cells as few rectangles: runs along each row, merged with identical runs below."""
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> first row
    rects: list[tuple[int, int, int, int]] = []
    for r in range(free.shape[0] + 1):
        runs: set[tuple[int, int]] = set()
        if r < free.shape[0]:
            blocked = np.concatenate(([False], ~free[r], [False]))
            edges = np.flatnonzero(blocked[1:] != blocked[:-1])
            runs = {(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])}
        for run in list(open_runs):
            if run not in runs:
                rects.append((open_runs.pop(run), r - 1, run[0], run[1]))
        for run in runs:
            open_runs.setdefault(run, r)
    return rects


def area_geojson(area: Area, frame: GeoFrame) -> dict[str, Any]:
    """The map's outline and its obstacles (merged blocked cells) as a FeatureCollection."""
    area = _check_area(area)
    free = area.free
    h, w = free.shape
    outline = _ring(frame, *area.cells_bounds(0, h - 1, 0, w - 1))
    obstacles = [[_ring(frame, *area.cells_bounds(r0, r1, c0, c1))] for r0, r1, c0, c1 in _blocked_rects(free)]
    features = [{"type": "Feature", "properties": {"kind": "map", "name": str(area.name),
                                                   "resolution_m": float(area.resolution)},
                 "geometry": {"type": "Polygon", "coordinates": [outline]}}]
    if obstacles:
        features.append({"type": "Feature", "properties": {"kind": "obstacles", "rectangles": len(obstacles)},
                         "geometry": {"type": "MultiPolygon", "coordinates": obstacles}})
    return {"type": "FeatureCollection", "features": features}


def cover_geojson(rects: Iterable[Rect], area: Area, frame: GeoFrame) -> dict[str, Any]:
    """One polygon per cover rectangle (``set`` is its index, as in the plan's sets)."""
    area = _check_area(area)
    features = []
    for i, q in enumerate(rects):
        if not isinstance(q, Rect):
            raise LogArgumentTypeError(f"cover rectangle {i} of type {type(q).__name__} not understood: "
                                       "an mtusp.cover.Rect expected")
        box = area.cells_bounds(q.r0, q.r1, q.c0, q.c1)
        features.append({"type": "Feature",
                          "properties": {"kind": "cover", "set": i, "cells": q.cell_count},
                          "geometry": {"type": "Polygon", "coordinates": [_ring(frame, *box)]}})
    return {"type": "FeatureCollection", "features": features}


def plan_geojson(plan: Plan, frame: GeoFrame) -> dict[str, Any]:
    """Each vehicle's route as a LineString and its surveillance points as a MultiPoint."""
    if not isinstance(plan, Plan):
        raise LogArgumentTypeError(f"plan of type {type(plan).__name__} not understood: an mtusp.document.Plan expected")
    features = []
    for v in plan.vehicles:
        xy = v.waypoints
        lat, lon, _ = frame.to_wgs84(xy[:, 0], xy[:, 1])
        coords = [[round(float(a), 8), round(float(b), 8)] for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat))]
        vid = v.id
        line = coords if len(coords) > 1 else coords * 2
        features.append({"type": "Feature", "properties": {"kind": "route", "vehicle": vid},
                         "geometry": {"type": "LineString", "coordinates": line}})
        seen = [coords[i] for i in v.surveillance]
        if seen:
            features.append({"type": "Feature", "properties": {"kind": "surveillance", "vehicle": vid},
                             "geometry": {"type": "MultiPoint", "coordinates": seen}})
    return {"type": "FeatureCollection", "features": features}
