"""The planner's Area and Cover as map-frame boxes: obstacles complete, cells the planner's own."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fleet.mapshapes import blocked_rects, cover_boxes, map_shapes
from fleet.reproduce import area_from_record
from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import iter_records
from mission_io.mcaplog.geojson import area_geojson
from mtusp.area import Area
from mtusp.cover import Cover, Rect

V1_LOG = Path(__file__).parents[1] / "data" / "runlog-v1.mcap"  # written by tests/data/make_runlog_v1.py
V1_FRAME = GeoFrame(59.0, 18.0, 10.0)
# 3 rows x 4 columns of 2 m cells; '#' blocked
GRID = ["..#.",
        "..#.",
        "#..."]


def _area():
    return Area(np.array([[ch == "." for ch in row] for row in GRID]), resolution=2.0)


def test_blocked_cells_become_rectangles_that_cover_exactly_them():
    free = np.array([[ch == "." for ch in row] for row in GRID])
    rects = blocked_rects(free)
    assert sorted(rects) == [(0, 1, 2, 2), (2, 2, 0, 0)]
    rng = np.random.default_rng(3)
    for _ in range(20):
        f = rng.random((9, 11)) < 0.6
        got = np.ones_like(f)
        for r0, r1, c0, c1 in blocked_rects(f):
            assert (~f[r0:r1 + 1, c0:c1 + 1]).all()  # only blocked cells
            assert got[r0:r1 + 1, c0:c1 + 1].all()  # no overlap
            got[r0:r1 + 1, c0:c1 + 1] = False
        assert np.array_equal(got, f)  # every blocked cell


def test_map_outline_and_obstacles_in_metres():
    shapes = map_shapes(_area())
    assert shapes.outline == (0.0, 0.0, 8.0, 6.0)  # 4 x 2 m by 3 x 2 m
    assert sorted(shapes.obstacles) == [(0.0, 0.0, 2.0, 2.0), (4.0, 2.0, 6.0, 6.0)]
    assert shapes.resolution_m == 2.0


def test_cell_boxes_are_the_planners_cells():
    # a cover rectangle's box has the planner's cell centres half a cell inside its corners
    area = Area(np.ones((5, 7), dtype=bool), resolution=0.5, origin=(-3.0, 2.0))
    (box,) = cover_boxes(Cover(rects=(Rect(1, 3, 2, 5),), kind="maximal", sensor_range_m=1.0, resolution_m=0.5), area)
    (cx0, cy1), (cx1, cy0) = area.cell_center(1, 2), area.cell_center(3, 5)
    assert box.box == pytest.approx((cx0 - 0.25, cy0 - 0.25, cx1 + 0.25, cy1 + 0.25))
    assert box.cells == 12
    assert cover_boxes([Rect(1, 3, 2, 5)], area) == (box,)  # its rectangles alone do as well


def test_planner_records_are_required_not_look_alikes():
    from types import SimpleNamespace

    fake = SimpleNamespace(free=np.ones((2, 2), dtype=bool), resolution=1.0, origin=(0.0, 0.0))
    with pytest.raises(TypeError, match="mtusp.area.Area"):
        map_shapes(fake)
    with pytest.raises(TypeError, match="mtusp.cover.Rect"):
        cover_boxes([(0, 1, 0, 1)], _area())


def test_the_map_drawn_today_is_the_map_an_earlier_log_holds():
    records = {r.topic: r.decoded() for r in iter_records(V1_LOG, ["/map", "/map/grid"])}
    area = area_from_record(records["/map/grid"])
    drawn = json.dumps(area_geojson(map_shapes(area), V1_FRAME), separators=(",", ":"))
    assert drawn == records["/map"]["geojson"]
