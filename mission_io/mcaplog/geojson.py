"""GeoJSON (WGS84, RFC 7946) of the map, the cover and the plan, for the log's Foxglove Map panel.

Map-frame rectangles become polygons through a :class:`~mission_io.geodesy.GeoFrame`. The
map and the cover arrive as plain records of map-frame boxes (:class:`MapShapes`,
:class:`CoverBox`): the cell geometry stays the planner's, and the caller turns the
planner's ``Area`` and ``Cover`` into these records (:mod:`fleet.mapshapes`). The routes come
from the typed plan document (:class:`mtusp.document.Plan`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from mission_io.geodesy import GeoFrame
from mtusp.document import Plan

from .errors import LogArgumentTypeError

Box = tuple[float, float, float, float]
"""A map-frame rectangle (xmin, ymin, xmax, ymax) in metres."""


@dataclass(frozen=True)
class MapShapes:
    """The map as map-frame boxes: its outline and its obstacles (blocked cells merged into boxes)."""

    name: str
    resolution_m: float
    outline: Box
    obstacles: tuple[Box, ...] = ()


@dataclass(frozen=True)
class CoverBox:
    """One cover rectangle: its map-frame box and how many cells it holds."""

    box: Box
    cells: int


def _ring(frame: GeoFrame, x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    xs = np.array([x0, x1, x1, x0, x0])
    ys = np.array([y0, y0, y1, y1, y0])
    lat, lon, _ = frame.to_wgs84(xs, ys)
    return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat)]


def area_geojson(shapes: MapShapes, frame: GeoFrame) -> dict[str, Any]:
    """The map's outline and its obstacles as a FeatureCollection."""
    if not isinstance(shapes, MapShapes):
        raise LogArgumentTypeError(f"map of type {type(shapes).__name__} not understood: "
                                   "a mission_io.mcaplog.geojson.MapShapes expected")
    obstacles = [[_ring(frame, *box)] for box in shapes.obstacles]
    features = [{"type": "Feature", "properties": {"kind": "map", "name": str(shapes.name),
                                                   "resolution_m": float(shapes.resolution_m)},
                 "geometry": {"type": "Polygon", "coordinates": [_ring(frame, *shapes.outline)]}}]
    if obstacles:
        features.append({"type": "Feature", "properties": {"kind": "obstacles", "rectangles": len(obstacles)},
                         "geometry": {"type": "MultiPolygon", "coordinates": obstacles}})
    return {"type": "FeatureCollection", "features": features}


def cover_geojson(boxes: Iterable[CoverBox], frame: GeoFrame) -> dict[str, Any]:
    """One polygon per cover rectangle (``set`` is its index, as in the plan's sets)."""
    features = []
    for i, q in enumerate(boxes):
        if not isinstance(q, CoverBox):
            raise LogArgumentTypeError(f"cover rectangle {i} of type {type(q).__name__} not understood: "
                                       "a mission_io.mcaplog.geojson.CoverBox expected")
        features.append({"type": "Feature",
                          "properties": {"kind": "cover", "set": i, "cells": int(q.cells)},
                          "geometry": {"type": "Polygon", "coordinates": [_ring(frame, *q.box)]}})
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
