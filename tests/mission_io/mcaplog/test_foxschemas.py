"""mission_io.mcaplog.foxschemas: the Foxglove well-known schemas are valid JSON Schemas under
Foxglove's names, their enums carry Foxglove's numbers, and they accept a message of that kind and
refuse a wrong one."""

from __future__ import annotations

import json

import jsonschema
import pytest

from mission_io.mcaplog import foxschemas as fs

TOP = {"foxglove.Grid": fs.GRID, "foxglove.SceneUpdate": fs.SCENE_UPDATE, "foxglove.PoseInFrame": fs.POSE_IN_FRAME,
       "foxglove.FrameTransform": fs.FRAME_TRANSFORM, "foxglove.Log": fs.LOG}

STAMP = {"sec": 1, "nsec": 500}
POSE = {"position": {"x": 1.0, "y": 2.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _validator(schema):
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


@pytest.mark.parametrize("name", sorted(TOP))
def test_each_top_schema_is_a_valid_json_schema_named_as_in_foxglove(name):
    schema = TOP[name]
    _validator(schema)
    assert schema["title"] == name and schema["type"] == "object" and schema["description"]
    assert json.loads(json.dumps(schema)) == schema   # what a channel's schema data carries


def _consts(enum: dict) -> dict:
    return {o["title"]: o["const"] for o in enum["oneOf"]}


def test_the_enums_have_foxgloves_numbers():
    numeric = _consts(fs.PACKED_ELEMENT_FIELD["properties"]["type"])
    assert numeric["UINT8"] == 1 and numeric["FLOAT32"] == 7 and numeric["FLOAT64"] == 8 and len(numeric) == 9
    assert _consts(fs.LINE["properties"]["type"]) == {"LINE_STRIP": 0, "LINE_LOOP": 1, "LINE_LIST": 2}
    assert _consts(fs.LOG["properties"]["level"]) == {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARNING": 3,
                                                      "ERROR": 4, "FATAL": 5}
    assert _consts(fs.SCENE_ENTITY_DELETION["properties"]["type"]) == {"MATCHING_ID": 0, "ALL": 1}


def test_a_grid_is_accepted_and_a_wrong_one_refused():
    v = _validator(fs.GRID)
    grid = {"timestamp": STAMP, "frame_id": "map", "pose": POSE, "column_count": 2,
            "cell_size": {"x": 0.5, "y": 0.5}, "row_stride": 2, "cell_stride": 1,
            "fields": [{"name": "free", "offset": 0, "type": 1}], "data": "AAE="}
    v.validate(grid)
    assert fs.GRID["properties"]["data"]["contentEncoding"] == "base64"
    assert not v.is_valid({**grid, "fields": [{"name": "free", "offset": 0, "type": 9}]})   # no NumericType 9
    assert not v.is_valid({**grid, "column_count": "2"})
    assert not v.is_valid({**grid, "timestamp": {"sec": -1, "nsec": 0}})


def test_a_scene_update_log_and_transform_are_accepted_and_wrong_ones_refused():
    scene = _validator(fs.SCENE_UPDATE)
    line = {"type": 0, "pose": POSE, "thickness": 0.1, "scale_invariant": False,
            "points": [{"x": 0.0, "y": 0.0, "z": 0.0}], "color": {"r": 1.0, "g": 0.0, "b": 0.0, "a": 1.0},
            "colors": [], "indices": []}
    update = {"deletions": [{"timestamp": STAMP, "type": 1, "id": ""}],
              "entities": [{"timestamp": STAMP, "frame_id": "map", "id": "route/ugv1", "lifetime": {"sec": 0, "nsec": 0},
                            "frame_locked": False, "metadata": [{"key": "k", "value": "v"}], "lines": [line],
                            "texts": [{"pose": POSE, "billboard": True, "font_size": 12.0, "scale_invariant": True,
                                       "color": {"r": 0, "g": 0, "b": 0, "a": 1}, "text": "ugv1"}]}]}
    scene.validate(update)
    assert not scene.is_valid({**update, "deletions": [{"timestamp": STAMP, "type": 2, "id": ""}]})
    assert not scene.is_valid({"entities": [{**update["entities"][0], "lines": [{**line, "thickness": "thin"}]}]})
    log = _validator(fs.LOG)
    log.validate({"timestamp": STAMP, "level": 3, "message": "ugv2 lost", "name": "mtusp", "file": "", "line": 0})
    assert not log.is_valid({"timestamp": STAMP, "level": 6, "message": "x"})
    assert not log.is_valid({"timestamp": STAMP, "level": 2, "message": "x", "line": -1})
    tf = _validator(fs.FRAME_TRANSFORM)
    tf.validate({"timestamp": STAMP, "parent_frame_id": "map", "child_frame_id": "ugv1",
                 "translation": POSE["position"], "rotation": POSE["orientation"]})
    assert not tf.is_valid({"timestamp": STAMP, "rotation": {"x": 0, "y": 0, "z": 0, "w": "one"}})
