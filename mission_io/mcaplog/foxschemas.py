"""JSON Schemas of the Foxglove well-known messages the live layers use (:mod:`.layers`).

Field names, types and enum values as in Foxglove's message schemas
(docs.foxglove.dev/docs/visualization/message-schemas), written out for the fields the layers
fill. Every channel stays JSON (``bytes`` fields are base64 strings with
``contentEncoding: base64``, which Foxglove decodes back to bytes), so the run log stays
readable by any MCAP reader and :mod:`.reader`, and the live server publishes the same bytes.
"""

from __future__ import annotations

from typing import Any

from .schemas import _TIME

_NUM = {"type": "number"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_INT = {"type": "integer"}


def _obj(title: str, **props: Any) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props}


def _arr(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def _enum(title: str, *names: str) -> dict[str, Any]:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


VECTOR3 = _obj("foxglove.Vector3", x=_NUM, y=_NUM, z=_NUM)
VECTOR2 = _obj("foxglove.Vector2", x=_NUM, y=_NUM)
POINT3 = _obj("foxglove.Point3", x=_NUM, y=_NUM, z=_NUM)
QUATERNION = _obj("foxglove.Quaternion", x=_NUM, y=_NUM, z=_NUM, w=_NUM)
POSE = _obj("foxglove.Pose", position=VECTOR3, orientation=QUATERNION)
COLOR = _obj("foxglove.Color", r=_NUM, g=_NUM, b=_NUM, a=_NUM)
DURATION = {**_TIME, "title": "duration"}

# PackedElementField.type: UNKNOWN 0, UINT8 1, INT8 2, UINT16 3, INT16 4, UINT32 5, INT32 6, FLOAT32 7, FLOAT64 8
PACKED_ELEMENT_FIELD = _obj(
    "foxglove.PackedElementField", name=_STR, offset=_INT,
    type=_enum("foxglove.NumericType", "UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32",
               "FLOAT32", "FLOAT64"))

GRID: dict[str, Any] = {
    **_obj("foxglove.Grid", timestamp=_TIME, frame_id=_STR, pose=POSE, column_count=_INT, cell_size=VECTOR2,
           row_stride=_INT, cell_stride=_INT, fields=_arr(PACKED_ELEMENT_FIELD),
           data={"type": "string", "contentEncoding": "base64"}),
    "description": "A 2D grid of data",
}

ARROW = _obj("foxglove.ArrowPrimitive", pose=POSE, shaft_length=_NUM, shaft_diameter=_NUM, head_length=_NUM,
             head_diameter=_NUM, color=COLOR)
CUBE = _obj("foxglove.CubePrimitive", pose=POSE, size=VECTOR3, color=COLOR)
SPHERE = _obj("foxglove.SpherePrimitive", pose=POSE, size=VECTOR3, color=COLOR)
CYLINDER = _obj("foxglove.CylinderPrimitive", pose=POSE, size=VECTOR3, bottom_scale=_NUM, top_scale=_NUM,
                color=COLOR)
LINE = _obj("foxglove.LinePrimitive", type=_enum("foxglove.LineType", "LINE_STRIP", "LINE_LOOP", "LINE_LIST"),
            pose=POSE, thickness=_NUM, scale_invariant=_BOOL, points=_arr(POINT3), color=COLOR,
            colors=_arr(COLOR), indices=_arr(_INT))
TRIANGLES = _obj("foxglove.TriangleListPrimitive", pose=POSE, points=_arr(POINT3), color=COLOR,
                 colors=_arr(COLOR), indices=_arr(_INT))
TEXT = _obj("foxglove.TextPrimitive", pose=POSE, billboard=_BOOL, font_size=_NUM, scale_invariant=_BOOL,
            color=COLOR, text=_STR)
MODEL = _obj("foxglove.ModelPrimitive", pose=POSE, scale=VECTOR3, color=COLOR, override_color=_BOOL, url=_STR,
             media_type=_STR, data={"type": "string", "contentEncoding": "base64"})
KEY_VALUE = _obj("foxglove.KeyValuePair", key=_STR, value=_STR)
SCENE_ENTITY = _obj("foxglove.SceneEntity", timestamp=_TIME, frame_id=_STR, id=_STR, lifetime=DURATION,
                    frame_locked=_BOOL, metadata=_arr(KEY_VALUE), arrows=_arr(ARROW), cubes=_arr(CUBE),
                    spheres=_arr(SPHERE), cylinders=_arr(CYLINDER), lines=_arr(LINE),
                    triangles=_arr(TRIANGLES), texts=_arr(TEXT), models=_arr(MODEL))
SCENE_ENTITY_DELETION = _obj("foxglove.SceneEntityDeletion", timestamp=_TIME,
                             type=_enum("foxglove.SceneEntityDeletionType", "MATCHING_ID", "ALL"), id=_STR)
SCENE_UPDATE: dict[str, Any] = {
    **_obj("foxglove.SceneUpdate", deletions=_arr(SCENE_ENTITY_DELETION), entities=_arr(SCENE_ENTITY)),
    "description": "An update to the entities displayed in a 3D scene",
}

POSE_IN_FRAME: dict[str, Any] = {
    **_obj("foxglove.PoseInFrame", timestamp=_TIME, frame_id=_STR, pose=POSE),
    "description": "A timestamped pose for an object or reference frame in 3D space",
}

FRAME_TRANSFORM: dict[str, Any] = {
    **_obj("foxglove.FrameTransform", timestamp=_TIME, parent_frame_id=_STR, child_frame_id=_STR,
           translation=VECTOR3, rotation=QUATERNION),
    "description": "A transform between two reference frames in 3D space",
}

LOG: dict[str, Any] = {
    **_obj("foxglove.Log", timestamp=_TIME,
           level=_enum("foxglove.LogLevel", "UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"),
           message=_STR, name=_STR, file=_STR, line={"type": "integer", "minimum": 0}),
    "description": "A log message",
}
