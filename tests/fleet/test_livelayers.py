"""fleet.livelayers: a live state (fed the records Zenoh brings) turned into the Foxglove layers."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from fleet.events import VehicleLost
from fleet.layerfeed import LayerFeed
from fleet.livelayers import LiveLayers
from fleet.livestate import UNSEEN, LiveState
from mission_io.mcaplog import layers, topics
from tests.fleet.test_livestate import _plan, _status


class Collect:
    def __init__(self):
        self.got = []

    def layer(self, layer, t_ns=None):
        self.got.append(layer)

    def of(self, topic):
        return [m.message for m in self.got if m.topic == topic]


@pytest.fixture()
def open_area():
    return mtusp.Area(np.ones((20, 30), dtype=bool), 1.0)


def test_the_state_as_it_stands_then_each_delta(open_area):
    live = LiveState(open_area)
    live.on_plan(_plan({"a": [[2.5, 2.5], [5.5, 2.5]], "b": [[25.5, 15.5], [20.5, 15.5]]}))
    live.on_status(_status("a", 2.5, 2.5))
    live.tick()
    sink = Collect()
    feed = LayerFeed(open_area, [sink], seen_period_s=0.0)
    layers_ = LiveLayers(live, feed)
    layers_.start()
    assert [m.topic for m in sink.got[:3]] == [topics.MAP_OCCUPANCY, topics.SEEN, topics.SCENE_ROUTES]
    (route_msg,) = sink.of(topics.SCENE_ROUTES)
    assert [e["id"] for e in route_msg["entities"]] == ["route/a", "route/b"]
    (body,) = sink.of(topics.SCENE_ROVERS)
    assert body["entities"][0]["id"] == "rover/a" and body["entities"][0]["cubes"][0]["size"]["x"] == 0.6
    assert body["entities"][0]["texts"][0]["text"] == "a driving AUTO 80%"   # state, mode, battery
    first_seen = layers.grid_cells(sink.of(topics.SEEN)[-1])
    assert ((first_seen == layers.SEEN) == (live.snapshot().seen_by != UNSEEN)).all()

    live.on_status(_status("b", 25.5, 15.5))
    live.on_event(VehicleLost(vehicle="a", cause="silence", detail="no status for 1.6 s", t_s=2.0).to_json())
    live.tick()
    snap = live.snapshot()
    last_seen = layers.grid_cells(sink.of(topics.SEEN)[-1])
    assert ((last_seen == layers.SEEN) == (snap.seen_by != UNSEEN)).all() and (last_seen == layers.SEEN).sum() > (
        first_seen == layers.SEEN).sum()
    tf = {m["child_frame_id"]: m for m in sink.of(topics.TF)}
    assert set(tf) == {"a", "b"} and tf["b"]["translation"] == {"x": 25.5, "y": 15.5, "z": 0.0}
    (pose_b,) = sink.of(topics.pose("b"))
    assert pose_b["frame_id"] == "map"
    assert any(line["level"] == 3 for line in sink.of(topics.LOG))          # the loss is a warning
    n = len(sink.got)
    layers_.stop()
    live.on_status(_status("b", 20.5, 15.5))
    live.tick()
    assert len(sink.got) == n                                               # stopped: nothing more
