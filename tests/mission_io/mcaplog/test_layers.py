"""The live layers as Foxglove messages, written into a real MCAP log and read back with the mcap reader."""

import base64
import json
import math

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader


from mission_io.mcaplog import LogError, RunLog, layers, topics
from mission_io.mcaplog.layers import RoverPose
from mtusp.document import Plan
from mtusp.vehicleplan import VehiclePlan


def _free():
    free = np.ones((4, 6), dtype=bool)
    free[0, 5] = False        # the north-east corner
    free[3, 0] = False        # the south-west corner
    return free


def _plan():
    return Plan(vehicles=(VehiclePlan(id="a", waypoints=np.array([[0.5, 0.5], [3.5, 0.5], [3.5, 2.5]]), surveillance=(1, 2)),
                          VehiclePlan(id="b", waypoints=np.array([[5.5, 3.5]]), surveillance=(0,))),
                sensor_range_m=3.0, alpha=1.0)


def _read(path):
    with open(path, "rb") as f:
        return [(ch.topic, sch.name, sch.encoding, json.loads(sch.data), json.loads(msg.data), msg.log_time)
                for sch, ch, msg in make_reader(f).iter_messages(log_time_order=True)]


def test_the_map_grid_holds_the_cells_with_the_south_row_first_and_reads_back():
    msg = layers.map_layer(_free(), 0.5, (10.0, 20.0), 3_000_000_001)
    m = msg.message
    assert msg.topic == topics.MAP_OCCUPANCY and m["frame_id"] == "map"
    assert m["column_count"] == 6 and m["cell_size"] == {"x": 0.5, "y": 0.5} and m["timestamp"] == {"sec": 3, "nsec": 1}
    assert m["pose"]["position"] == {"x": 10.0, "y": 20.0, "z": 0.0}
    raw = np.frombuffer(base64.b64decode(m["data"]), dtype=np.uint8).reshape(4, 6)
    assert raw[0, 0] == layers.BLOCKED and raw[3, 5] == layers.BLOCKED and raw.sum() == 2 * layers.BLOCKED
    assert (layers.grid_cells(m) == np.where(_free(), 0, 100)).all()
    jsonschema.validate(m, msg.schema)


def test_the_seen_grid_tells_seen_from_still_to_see_from_neither():
    seen = np.zeros((4, 6), dtype=bool)
    seen[1, 2] = True
    target = _free()
    cells = layers.grid_cells(layers.seen_layer(seen, target, 1.0, (0.0, 0.0), 1).message)
    assert cells[1, 2] == layers.SEEN and cells[0, 5] == layers.NOT_TARGET and cells[2, 2] == layers.TO_SEE
    assert ((cells == layers.SEEN) == seen).all()
    with pytest.raises(LogError, match="differ"):
        layers.seen_layer(seen, target[:2], 1.0, (0.0, 0.0), 1)


def test_a_rover_is_a_body_turned_to_its_heading_a_pose_and_a_transform_in_the_map_frame():
    scene, pose, tf = layers.rover_layers(RoverPose("a", 2.0, 3.0, yaw_deg=layers.map_yaw_deg(0.0), body_m=0.8,
                                                    label="AUTO"), 7)
    (ent,) = scene.message["entities"]
    assert ent["id"] == "rover/a" and ent["frame_id"] == "map" and ent["texts"][0]["text"] == "a AUTO"
    q = ent["cubes"][0]["pose"]["orientation"]       # compass heading north = yaw +90 deg in ENU
    assert math.isclose(2 * math.atan2(q["z"], q["w"]), math.pi / 2)
    assert ent["cubes"][0]["size"]["x"] == 0.8 and all(k in ent for k in ("spheres", "lines", "models"))
    assert pose.topic == topics.pose("a") and pose.message["frame_id"] == "map"
    assert pose.message["pose"]["position"] == {"x": 2.0, "y": 3.0, "z": 0.0}
    assert tf.topic == topics.TF and tf.message["parent_frame_id"] == "map" and tf.message["child_frame_id"] == "a"
    for m in (scene, pose, tf):
        jsonschema.validate(m.message, m.schema)
    with pytest.raises(LogError, match="finite"):
        layers.rover_layers(RoverPose("a", math.nan, 0.0), 7)


def test_routes_replace_the_last_plan_and_events_are_log_lines():
    msg = layers.routes_layer(layers.plan_routes(_plan()), 3, 5, layers.plan_views(_plan()))
    assert msg.message["deletions"][0]["type"] == 1               # ALL: the last plan's routes go
    a, b = msg.message["entities"]
    assert a["id"] == "route/a" and [(p["x"], p["y"]) for p in a["lines"][0]["points"]] == [(0.5, 0.5), (3.5, 0.5),
                                                                                             (3.5, 2.5)]
    assert len(a["spheres"]) == 2 and b["metadata"] == [{"key": "plan_version", "value": "3"}]
    jsonschema.validate(msg.message, msg.schema)
    lost = layers.event_layer("lost", 9, {"vehicle": "b", "cause": "silence"})
    assert lost.topic == topics.LOG and lost.message["level"] == 3 and lost.message["name"] == "b"
    assert lost.message["message"] == "lost cause=silence"
    assert layers.event_layer("plan", 9, {"version": 2}).message["level"] == 2


def test_the_layers_in_a_run_log_read_back_with_the_mcap_reader(tmp_path):
    path = tmp_path / "run.mcap"
    seen = np.zeros((4, 6), dtype=bool)
    seen[:2, :3] = True
    with RunLog(path) as log:
        log.layer(layers.map_layer(_free(), 1.0, (0.0, 0.0), 10), 10)
        log.layer(layers.seen_layer(seen, _free(), 1.0, (0.0, 0.0), 20), 20)
        for m in layers.rover_layers(RoverPose("a", 1.0, 1.0, 0.0), 30):
            log.layer(m, 30)
        log.layer(layers.routes_layer(layers.plan_routes(_plan()), 1, 40), 40)
    records = _read(path)
    assert [(t, name, enc) for t, name, enc, *_ in records] == [
        (topics.MAP_OCCUPANCY, "foxglove.Grid", "jsonschema"), (topics.SEEN, "foxglove.Grid", "jsonschema"),
        (topics.SCENE_ROVERS, "foxglove.SceneUpdate", "jsonschema"),
        (topics.pose("a"), "foxglove.PoseInFrame", "jsonschema"), (topics.TF, "foxglove.FrameTransform", "jsonschema"),
        (topics.SCENE_ROUTES, "foxglove.SceneUpdate", "jsonschema")]
    for _, _, _, schema, msg, _ in records:
        jsonschema.validate(msg, schema)
    seen_msg = records[1][4]
    assert records[1][3]["properties"]["data"]["contentEncoding"] == "base64"
    assert ((layers.grid_cells(seen_msg) == layers.SEEN) == seen).all()
    assert topics.parse(topics.pose("a")) == topics.VehicleTopic(topics.POSE, "a")


def test_a_compass_heading_is_a_yaw_in_the_map_frame_however_the_map_is_turned():
    assert layers.map_yaw_deg(0.0) == 90.0 and layers.map_yaw_deg(90.0) == 0.0 and layers.map_yaw_deg(180.0) == 270.0
    assert layers.map_yaw_deg(90.0, bearing_deg=0.0) == 270.0      # x axis north: heading east is -90 deg
    assert layers.map_yaw_deg(None) is None


def test_grid_cells_refuses_a_message_that_is_not_a_grid():
    with pytest.raises(LogError, match="grid message not understood"):
        layers.grid_cells({"column_count": 4, "row_stride": 4, "data": base64.b64encode(b"abc").decode()})
    with pytest.raises(LogError, match="grid message not understood"):
        layers.grid_cells({"data": ""})


def test_layers_refuse_what_they_cannot_draw():
    with pytest.raises(LogError, match="resolution_m"):
        layers.map_layer(_free(), 0.0, (0.0, 0.0), 1)
    with pytest.raises(LogError, match="Plan expected"):
        layers.plan_routes({"vehicles": []})

