"""Map, cover and plan as WGS84 GeoJSON: corners where the frame puts them, records of boxes required."""

from __future__ import annotations

import json

import pytest

from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import RunLog, iter_records
from mission_io.mcaplog.geojson import CoverBox, MapShapes, area_geojson, cover_geojson, plan_geojson
from mtusp.document import Plan

FRAME = GeoFrame(59.0, 18.0, 10.0)
# a 8 m x 6 m map with two obstacles (map-frame boxes, metres)
SHAPES = MapShapes(name="tiny", resolution_m=2.0, outline=(0.0, 0.0, 8.0, 6.0),
                   obstacles=((4.0, 2.0, 6.0, 6.0), (0.0, 0.0, 2.0, 2.0)))


def test_area_outline_corners_sit_where_the_frame_puts_them():
    fc = area_geojson(SHAPES, FRAME)
    outline = fc["features"][0]["geometry"]["coordinates"][0]
    lat, lon, _ = FRAME.to_wgs84(8.0, 6.0)  # the map's top-right corner
    assert outline[2] == pytest.approx([lon, lat], abs=1e-8)
    assert outline[0] == pytest.approx([18.0, 59.0], abs=1e-8) and outline[0] == outline[-1]
    assert fc["features"][0]["properties"] == {"kind": "map", "name": "tiny", "resolution_m": 2.0}
    obstacles = fc["features"][1]
    assert obstacles["properties"] == {"kind": "obstacles", "rectangles": 2}
    lat, lon, _ = FRAME.to_wgs84(4.0, 2.0)
    assert obstacles["geometry"]["coordinates"][0][0][0] == pytest.approx([lon, lat], abs=1e-8)


def test_a_map_without_obstacles_has_its_outline_only():
    fc = area_geojson(MapShapes("open", 1.0, (0.0, 0.0, 3.0, 3.0)), FRAME)
    assert [f["properties"]["kind"] for f in fc["features"]] == ["map"]


def test_cover_and_plan_features():
    cover = cover_geojson([CoverBox((0.0, 2.0, 4.0, 6.0), 6)], FRAME)
    (feature,) = cover["features"]
    assert feature["properties"] == {"kind": "cover", "set": 0, "cells": 6}
    lat, lon, _ = FRAME.to_wgs84(4.0, 6.0)
    assert feature["geometry"]["coordinates"][0][2] == pytest.approx([lon, lat], abs=1e-8)
    plan = Plan.from_json({"vehicles": [{"id": "ugv1", "waypoints": [[1, 1], [1, 5], [7, 5]], "surveillance": [2]}],
                           "sensor_range": 4.0, "alpha": 1.0})
    fc = plan_geojson(plan, FRAME)
    route, seen = fc["features"]
    assert route["properties"]["vehicle"] == "ugv1" and len(route["geometry"]["coordinates"]) == 3
    assert seen["geometry"]["coordinates"] == [route["geometry"]["coordinates"][2]]


def test_a_one_waypoint_route_is_still_a_line():
    plan = Plan.from_json({"vehicles": [{"id": "ugv1", "waypoints": [[1, 1]], "surveillance": []}],
                           "sensor_range": 4.0, "alpha": 1.0})
    (route,) = plan_geojson(plan, FRAME)["features"]
    a, b = route["geometry"]["coordinates"]
    assert a == b


def test_runlog_map_and_plan_with_a_frame(tmp_path):
    path = tmp_path / "geo.mcap"
    with RunLog(path) as log:
        log.map(SHAPES, cover=[CoverBox((0.0, 0.0, 4.0, 6.0), 6)], frame=FRAME, t_ns=1)
        log.plan({"vehicles": [{"id": "ugv1", "waypoints": [[1, 1], [1, 5]], "surveillance": []}],
                  "sensor_range": None, "alpha": 1.0}, 0, "initial", t_ns=2, frame=FRAME)
    got = {r.topic: json.loads(r.decoded()["geojson"]) for r in iter_records(path, ["/map", "/cover", "/plan/geojson"])}
    assert got["/map"]["features"][0]["properties"]["kind"] == "map"
    assert got["/cover"]["features"][0]["properties"]["cells"] == 6
    assert got["/plan/geojson"]["features"][0]["geometry"]["type"] == "LineString"


def test_map_boxes_without_a_frame_are_a_type_error(tmp_path):
    with RunLog(tmp_path / "noframe.mcap") as log:
        with pytest.raises(TypeError, match="frame=GeoFrame"):
            log.map(SHAPES)


def test_records_of_boxes_are_required_not_look_alikes():
    from types import SimpleNamespace

    fake = SimpleNamespace(name="x", resolution_m=1.0, outline=(0.0, 0.0, 1.0, 1.0), obstacles=())
    with pytest.raises(TypeError, match="MapShapes"):
        area_geojson(fake, FRAME)
    with pytest.raises(TypeError, match="CoverBox"):
        cover_geojson([(0.0, 0.0, 1.0, 1.0)], FRAME)
    with pytest.raises(TypeError, match="mtusp.document.Plan"):
        plan_geojson({"vehicles": []}, FRAME)
