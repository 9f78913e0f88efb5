"""The planner's map and cover as the log's plain records of map-frame boxes.

:mod:`mission_io.mcaplog.geojson` draws :class:`~mission_io.mcaplog.geojson.MapShapes` and
:class:`~mission_io.mcaplog.geojson.CoverBox` records; it does not know the planner. This module
makes them from an :class:`mtusp.area.Area` (blocked cells merged into few rectangles) and a
:class:`mtusp.cover.Cover` (or its rectangles), with the planner's own cell geometry
(:meth:`~mtusp.area.Area.cells_bounds`).
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from mission_io.mcaplog.geojson import CoverBox, MapShapes
from mtusp.area import Area
from mtusp.cover import Cover, Rect


def _check_area(area: object) -> Area:
    if not isinstance(area, Area):
        raise TypeError(f"area of type {type(area).__name__} not understood: an mtusp.area.Area expected")
    return area


def blocked_rects(free: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Blocked cells as few (r0, r1, c0, c1) rectangles: runs along each row, merged with identical runs below."""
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


def map_shapes(area: Area) -> MapShapes:
    """The map's outline and obstacles as map-frame boxes."""
    area = _check_area(area)
    h, w = area.free.shape
    obstacles = tuple(area.cells_bounds(r0, r1, c0, c1) for r0, r1, c0, c1 in blocked_rects(area.free))
    return MapShapes(name=str(area.name), resolution_m=float(area.resolution),
                     outline=area.cells_bounds(0, h - 1, 0, w - 1), obstacles=obstacles)


def cover_boxes(cover: Cover | Iterable[Rect], area: Area) -> tuple[CoverBox, ...]:
    """One map-frame box per cover rectangle, in the cover's order (the plan's set indices)."""
    area = _check_area(area)
    out = []
    for i, q in enumerate(cover.rects if isinstance(cover, Cover) else cover):
        if not isinstance(q, Rect):
            raise TypeError(f"cover rectangle {i} of type {type(q).__name__} not understood: "
                            "an mtusp.cover.Rect expected")
        out.append(CoverBox(area.cells_bounds(q.r0, q.r1, q.c0, q.c1), q.cell_count))
    return tuple(out)
