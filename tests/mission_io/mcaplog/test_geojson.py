"""Map, cover and plan as WGS84 GeoJSON: corners where the frame puts them, obstacles complete."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import RunLog, iter_records
from mission_io.mcaplog.geojson import _blocked_rects, area_geojson, cover_geojson, plan_geojson
from mtusp.area import Area
from mtusp.cover import Rect
from mtusp.document import Plan

FRAME = GeoFrame(59.0, 18.0, 10.0)
# 3 rows x 4 columns of 2 m cells; '#' blocked
GRID = ["..#.",
        "..#.",
        "#..."]


def _area():
    return Area(np.array([[ch == "." for ch in row] for row in GRID]), resolution=2.0)


def test_blocked_cells_become_rectangles_that_cover_exactly_them():
    free = np.array([[ch == "." for ch in row] for row in GRID])
    rects = _blocked_rects(free)
    assert sorted(rects) == [(0, 1, 2, 2), (2, 2, 0, 0)]
    rng = np.random.default_rng(3)
    for _ in range(20):
        f = rng.random((9, 11)) < 0.6
        got = np.ones_like(f)
        for r0, r1, c0, c1 in _blocked_rects(f):
            assert (~f[r0:r1 + 1, c0:c1 + 1]).all()  # only blocked cells
            assert got[r0:r1 + 1, c0:c1 + 1].all()  # no overlap
            got[r0:r1 + 1, c0:c1 + 1] = False
        assert np.array_equal(got, f)  # every blocked cell


def test_area_outline_corners_sit_where_the_frame_puts_them():
    fc = area_geojson(_area(), FRAME)
    outline = fc["features"][0]["geometry"]["coordinates"][0]
    lat, lon, _ = FRAME.to_wgs84(8.0, 6.0)  # the map's top-right corner (4 x 2 m, 3 x 2 m)
    assert outline[2] == pytest.approx([lon, lat], abs=1e-8)
    assert outline[0] == pytest.approx([18.0, 59.0], abs=1e-8) and outline[0] == outline[-1]
    obstacles = fc["features"][1]["geometry"]["coordinates"]
    assert len(obstacles) == 2


def test_cover_and_plan_features():
    cover = cover_geojson([Rect(0, 2, 0, 1)], _area(), FRAME)
    (feature,) = cover["features"]
    assert feature["properties"] == {"kind": "cover", "set": 0, "cells": 6}
    plan = Plan.from_json({"vehicles": [{"id": "ugv1", "waypoints": [[1, 1], [1, 5], [7, 5]], "surveillance": [2]}],
                           "sensor_range": 4.0, "alpha": 1.0})
    fc = plan_geojson(plan, FRAME)
    route, seen = fc["features"]
    assert route["properties"]["vehicle"] == "ugv1" and len(route["geometry"]["coordinates"]) == 3
    assert seen["geometry"]["coordinates"] == [route["geometry"]["coordinates"][2]]


def test_runlog_map_and_plan_with_a_frame(tmp_path):
    path = tmp_path / "geo.mcap"
    with RunLog(path) as log:
        log.map(_area(), cover=[Rect(0, 2, 0, 1)], frame=FRAME, t_ns=1)
        log.plan({"vehicles": [{"id": "ugv1", "waypoints": [[1, 1], [1, 5]], "surveillance": []}],
                  "sensor_range": None, "alpha": 1.0}, 0, "initial", t_ns=2, frame=FRAME)
    got = {r.topic: json.loads(r.decoded()["geojson"]) for r in iter_records(path, ["/map", "/cover", "/plan/geojson"])}
    assert got["/map"]["features"][0]["properties"]["kind"] == "map"
    assert got["/cover"]["features"][0]["properties"]["cells"] == 6
    assert got["/plan/geojson"]["features"][0]["geometry"]["type"] == "LineString"


def test_map_of_a_planner_area_without_a_frame_is_a_type_error(tmp_path):
    with RunLog(tmp_path / "noframe.mcap") as log:
        with pytest.raises(TypeError, match="frame=GeoFrame"):
            log.map(_area())


def test_cell_polygons_are_the_planners_cells():
    # a cover rectangle's polygon has the planner's cell centres half a cell inside its corners
    area = Area(np.ones((5, 7), dtype=bool), resolution=0.5, origin=(-3.0, 2.0))
    (feature,) = cover_geojson([Rect(1, 3, 2, 5)], area, FRAME)["features"]
    ring = feature["geometry"]["coordinates"][0]
    (cx0, cy1), (cx1, cy0) = area.cell_center(1, 2), area.cell_center(3, 5)
    for (lon, lat), (x, y) in zip(ring, [(cx0 - 0.25, cy0 - 0.25), (cx1 + 0.25, cy0 - 0.25),
                                        (cx1 + 0.25, cy1 + 0.25), (cx0 - 0.25, cy1 + 0.25)]):
        want_lat, want_lon, _ = FRAME.to_wgs84(x, y)
        assert (lon, lat) == pytest.approx((want_lon, want_lat), abs=1e-8)
    assert area.cells_bounds(0, 4, 0, 6) == (-3.0, 2.0, 0.5, 4.5)


def test_planner_records_are_required_not_look_alikes():
    from types import SimpleNamespace

    fake = SimpleNamespace(free=np.ones((2, 2), dtype=bool), resolution=1.0, origin=(0.0, 0.0))
    with pytest.raises(TypeError, match="mtusp.area.Area"):
        area_geojson(fake, FRAME)
    with pytest.raises(TypeError, match="mtusp.cover.Rect"):
        cover_geojson([(0, 1, 0, 1)], _area(), FRAME)
    with pytest.raises(TypeError, match="mtusp.document.Plan"):
        plan_geojson({"vehicles": []}, FRAME)
