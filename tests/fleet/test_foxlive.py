"""fleet.foxlive: the SDK's Foxglove WebSocket server publishing the live layers, checked with a real
client of the protocol (Node, @foxglove/ws-protocol): subscribe, decode, check the content."""

from __future__ import annotations

import base64
import threading

import numpy as np
import pytest

import mtusp
from fleet.foxlive import FoxgloveLive, FoxgloveLiveError
from fleet.layerfeed import LayerFeed
from mission_io.mcaplog import layers, topics
from mission_io.mcaplog.layers import RoverPose
from tests.fleet.foxclient import fox_client  # noqa: F401  (the fixture)


@pytest.fixture()
def area():
    free = np.ones((8, 10), dtype=bool)
    free[2:6, 4] = False
    return mtusp.Area(free, 0.5, (100.0, 200.0), name="wall")


def test_a_client_that_joins_late_gets_the_scene_and_the_rovers_in_the_map_frame(area, fox_client):  # noqa: F811
    feed = LayerFeed(area)
    seen = np.zeros_like(area.free)
    seen[:3, :3] = True
    feed.map()
    feed.seen(seen, area.free)
    feed.routes([("a", [[100.5, 200.5], [103.0, 203.0]]), ("b", [[102.0, 201.0], [104.0, 203.5]]),
                 ("c", [[101.0, 201.0]])], 4)
    live = FoxgloveLive(feed, port=0, vehicles=("a", "b", "c"))   # their pose topics advertised at once
    stop = threading.Event()

    def drive():   # the rovers' poses come on at 10 Hz, as statuses do
        k = 0
        while not stop.wait(0.1):
            k += 1
            for i, v in enumerate("abc"):
                feed.rover(RoverPose(v, 100.0 + i, 201.0 + 0.01 * k, yaw_deg=90.0, label="AUTO"))
    thread = threading.Thread(target=drive, daemon=True)
    try:
        assert live.url.startswith("ws://127.0.0.1:") and live.port > 0
        proc = fox_client.start(live.url, rovers=3)
        thread.start()
        code, got = fox_client.result(proc)
    finally:
        stop.set()
        thread.join(5)
        live.close()
    assert code == 0, got
    assert got["channels"]["/seen"] == {"schemaName": "foxglove.Grid", "encoding": "json",
                                        "schemaEncoding": "jsonschema"}
    assert got["channels"]["/scene/rovers"]["schemaName"] == "foxglove.SceneUpdate"
    occ, seen_grid = got["grids"]["/map/occupancy"], got["grids"]["/seen"]
    assert (occ["column_count"], occ["rows"], occ["frame_id"]) == (10, 8, "map")           # the grid's size
    assert occ["cell_size"] == {"x": 0.5, "y": 0.5} and occ["origin"] == {"x": 100, "y": 200, "z": 0}
    assert occ["values"] == {"0": 76, "100": 4}
    cells = layers.grid_cells({"column_count": 10, "row_stride": 10, "data": seen_grid["data"]})
    assert ((cells == layers.SEEN) == seen).all()                                         # the seen cells
    assert sorted(got["rovers"]) == ["rover/a", "rover/b", "rover/c"]                     # the rover count
    assert got["rovers"]["rover/b"]["frame_id"] == "map" and got["rovers"]["rover/b"]["text"] == "b AUTO"
    assert got["routes"] == ["route/a", "route/b", "route/c"]
    pose = got["poses"]["/fleet/b/pose"]                                                  # a pose in the map frame
    assert pose["frame_id"] == "map" and pose["pose"]["position"]["x"] == 101.0
    assert 201.0 < pose["pose"]["position"]["y"] < 210.0
    q = pose["pose"]["orientation"]                                                       # yaw 90 deg: facing +y
    assert q["z"] == pytest.approx(2 ** -0.5) and q["w"] == pytest.approx(2 ** -0.5)
    assert got["tf"]["c"]["parent_frame_id"] == "map" and got["tf"]["c"]["translation"]["x"] == 102.0
    assert base64.b64decode(seen_grid["data"])  # real bytes came


def test_a_taken_port_is_one_clear_error(area):
    feed = LayerFeed(area)
    first = FoxgloveLive(feed, port=0)
    try:
        with pytest.raises(FoxgloveLiveError, match=f"cannot serve Foxglove on 127.0.0.1:{first.port}"):
            FoxgloveLive(feed, port=first.port)
    finally:
        first.close()
        first.close()   # idempotent


def test_the_layout_opens_the_3d_panel_on_the_map_frame_with_every_layer_and_the_log():
    import json
    from pathlib import Path

    layout = json.loads((Path(__file__).parents[2] / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    (three_d,) = [v for k, v in panels.items() if k.startswith("3D!")]
    assert three_d["followTf"] == topics.MAP_FRAME
    assert set(three_d["topics"]) == {topics.MAP_OCCUPANCY, topics.SEEN, topics.SCENE_ROUTES, topics.SCENE_ROVERS}
    assert three_d["topics"][topics.SEEN]["colorField"] == "value" and three_d["topics"][topics.SEEN]["maxValue"] == 2
    (log_panel,) = [v for k, v in panels.items() if k.startswith("RosOut!")]
    assert log_panel["topicToRender"] == topics.LOG

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)   # every panel is placed, none missing
