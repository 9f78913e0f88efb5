"""GeoJSON (WGS84, RFC 7946) of the map, the cover and the plan, for the log's Foxglove Map panel.

Map-frame rectangles become polygons through a :class:`~mission_io.geodesy.GeoFrame`.
The functions take the planner's records by shape only (``area.free``, ``area.resolution``,
``area.origin``; cover rectangles with ``r0, r1, c0, c1``; the plan JSON), so mission_io does
not import the planner.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np

from mission_io.geodesy import GeoFrame


def _ring(frame: GeoFrame, x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    xs = np.array([x0, x1, x1, x0, x0])
    ys = np.array([y0, y0, y1, y1, y0])
    lat, lon, _ = frame.to_wgs84(xs, ys)
    return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat)]


def _cells_box(area: Any, r0: int, r1: int, c0: int, c1: int) -> tuple[float, float, float, float]:
    """Map-frame (x0, y0, x1, y1) of cells r0..r1 x c0..c1 (inclusive, rows from the top)."""
    res = float(area.resolution)
    ox, oy = (float(v) for v in area.origin)
    height = np.asarray(area.free).shape[0]
    return ox + c0 * res, oy + (height - r1 - 1) * res, ox + (c1 + 1) * res, oy + (height - r0) * res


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


def area_geojson(area: Any, frame: GeoFrame) -> dict[str, Any]:
    """The map's outline and its obstacles (merged blocked cells) as a FeatureCollection."""
    free = np.asarray(area.free, dtype=bool)
    h, w = free.shape
    outline = _ring(frame, *_cells_box(area, 0, h - 1, 0, w - 1))
    obstacles = [[_ring(frame, *_cells_box(area, r0, r1, c0, c1))] for r0, r1, c0, c1 in _blocked_rects(free)]
    features = [{"type": "Feature", "properties": {"kind": "map", "name": str(getattr(area, "name", "area")),
                                                   "resolution_m": float(area.resolution)},
                 "geometry": {"type": "Polygon", "coordinates": [outline]}}]
    if obstacles:
        features.append({"type": "Feature", "properties": {"kind": "obstacles", "rectangles": len(obstacles)},
                         "geometry": {"type": "MultiPolygon", "coordinates": obstacles}})
    return {"type": "FeatureCollection", "features": features}


def cover_geojson(rects: Iterable[Any], area: Any, frame: GeoFrame) -> dict[str, Any]:
    """One polygon per cover rectangle (``set`` is its index, as in the plan's sets)."""
    features = []
    for i, q in enumerate(rects):
        box = _cells_box(area, q.r0, q.r1, q.c0, q.c1)
        features.append({"type": "Feature",
                          "properties": {"kind": "cover", "set": i,
                                         "cells": (q.r1 - q.r0 + 1) * (q.c1 - q.c0 + 1)},
                          "geometry": {"type": "Polygon", "coordinates": [_ring(frame, *box)]}})
    return {"type": "FeatureCollection", "features": features}


def plan_geojson(plan_json: dict[str, Any], frame: GeoFrame) -> dict[str, Any]:
    """Each vehicle's route as a LineString and its surveillance points as a MultiPoint."""
    features = []
    for v in plan_json.get("vehicles", []):
        pts: Sequence[Sequence[float]] = v.get("waypoints", [])
        if not pts:
            continue
        xy = np.asarray(pts, dtype=float).reshape(-1, 2)
        lat, lon, _ = frame.to_wgs84(xy[:, 0], xy[:, 1])
        coords = [[round(float(a), 8), round(float(b), 8)] for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat))]
        vid = str(v.get("id", "?"))
        line = coords if len(coords) > 1 else coords * 2
        features.append({"type": "Feature", "properties": {"kind": "route", "vehicle": vid},
                         "geometry": {"type": "LineString", "coordinates": line}})
        seen = [coords[i] for i in v.get("surveillance", []) if 0 <= int(i) < len(coords)]
        if seen:
            features.append({"type": "Feature", "properties": {"kind": "surveillance", "vehicle": vid},
                             "geometry": {"type": "MultiPoint", "coordinates": seen}})
    return {"type": "FeatureCollection", "features": features}
