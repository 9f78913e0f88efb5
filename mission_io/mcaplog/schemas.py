"""The JSON Schemas of every channel an mtusp run log holds, each declared here once (names: .topics).

Every channel is JSON-encoded (``message_encoding="json"``) with a JSON Schema
(``schema encoding="jsonschema"``), so any MCAP reader decodes the log without
our code. Positions use Foxglove's well-known ``foxglove.LocationFix`` and the
map and cover ``foxglove.GeoJSON`` (field names as in github.com/foxglove/schemas),
so a log opens on Foxglove's Map panel.
"""

from __future__ import annotations

from typing import Any

from mtusp.document import plan_schema

from . import topics

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"

# Topic names live in .topics (the vehicle-id rule in mtusp.document); these names are kept for the writer and readers.
TOPIC_PLAN = topics.PLAN
TOPIC_EVENTS = topics.EVENTS
TOPIC_MAP = topics.MAP
TOPIC_COVER = topics.COVER
TOPIC_PLAN_GEOJSON = topics.PLAN_GEOJSON
TOPIC_PLAN_REQUEST = topics.PLAN_REQUEST
TOPIC_MAP_GRID = topics.MAP_GRID
TOPIC_PARAMS = topics.PARAMS
check_vehicle = topics.check_vehicle
status_topic = topics.status
fix_topic = topics.fix
mavlink_topic = topics.mavlink
vehicle_of_topic = topics.vehicle_of


_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}

# Foxglove's well-known schemas, field for field.
LOCATION_FIX: dict[str, Any] = {
    "title": "foxglove.LocationFix",
    "description": "A navigation satellite fix for any Global Navigation Satellite System",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "latitude": {"type": "number", "description": "Latitude in degrees"},
        "longitude": {"type": "number", "description": "Longitude in degrees"},
        "altitude": {"type": "number", "description": "Altitude in meters"},
        "position_covariance": {
            "type": "array",
            "items": {"type": "number"},
            "minItems": 9,
            "maxItems": 9,
        },
        "position_covariance_type": {
            "title": "foxglove.PositionCovarianceType",
            "oneOf": [
                {"title": "UNKNOWN", "const": 0},
                {"title": "APPROXIMATED", "const": 1},
                {"title": "DIAGONAL_KNOWN", "const": 2},
                {"title": "KNOWN", "const": 3},
            ],
        },
    },
}

GEOJSON: dict[str, Any] = {
    "title": "foxglove.GeoJSON",
    "description": "GeoJSON data for annotating maps",
    "type": "object",
    "properties": {"geojson": {"type": "string", "description": "GeoJSON data encoded as a UTF-8 string"}},
}

PLAN: dict[str, Any] = {
    "title": "mtusp.Plan",
    "description": "A fleet plan (the plan file of docs/plan-format.md) with its version and the reason it was made",
    "type": "object",
    "required": ["version", "reason", "plan"],
    "properties": {
        "version": {"type": "integer", "minimum": 0},
        "reason": {"type": "string", "description": "why this plan was made: initial, replan after ugv2 lost, ..."},
        "plan": plan_schema(),  # mtusp/schemas/plan.schema.json as it is
    },
}

EVENT: dict[str, Any] = {
    "title": "mtusp.Event",
    "description": "A fleet event: dropout, replan, upload result, coverage reached, ...",
    "type": "object",
    "required": ["kind", "time_ns"],
    "properties": {
        "kind": {"type": "string"},
        "time_ns": {"type": "integer", "description": "event time, integer nanoseconds since the Unix epoch"},
        "vehicle": {"type": "string"},
    },
    "additionalProperties": True,
}

MAVLINK_FRAME: dict[str, Any] = {
    "title": "mtusp.MavlinkFrame",
    "description": "One raw MAVLink frame, byte for byte, as received (rx) from or sent (tx) to the autopilot",
    "type": "object",
    "required": ["direction", "data"],
    "properties": {
        "direction": {"type": "string", "enum": ["rx", "tx"]},
        "data": {"type": "string", "contentEncoding": "base64", "description": "the frame's bytes"},
        "length": {"type": "integer", "description": "frame length in bytes"},
        "version": {"type": "integer", "description": "MAVLink version from the start byte (1 or 2; 0 unknown)"},
        "msgid": {"type": "integer"},
        "sysid": {"type": "integer"},
        "compid": {"type": "integer"},
        "seq": {"type": "integer"},
    },
}

# The planning inputs (fleet.reproduce plans again from them) and the parameters a run changed.
GRID: dict[str, Any] = {
    "title": "mtusp.Grid", "type": "object",
    "description": "The occupancy grid the fleet plans on: row 0 is the north row; free cells are 1 bits "
                   "(numpy.packbits of the row-major grid, base64).",
    "properties": {"name": {"type": "string"}, "height": {"type": "integer"}, "width": {"type": "integer"},
                   "resolution_m": {"type": "number"}, "origin_m": {"type": "array", "items": {"type": "number"}},
                   "free_packbits_b64": {"type": "string"}},
    "required": ["height", "width", "resolution_m", "origin_m", "free_packbits_b64"],
}

PLAN_REQUEST: dict[str, Any] = {
    "title": "mtusp.PlanRequest", "type": "object",
    "description": "What the planner was given for plan `version`; `iterations` is how many search iterations "
                   "the run did, so mtusp.plan(..., iterations=iterations, replay=<the plan's stats.replay>, "
                   "time_limit_s=None) plans it again.",
    "properties": {
        "version": {"type": "integer"}, "reason": {"type": "string"},
        "vehicle_ids": {"type": "array", "items": {"type": "string"}},
        "starts_m": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
        "sensor_range_m": {"type": ["number", "null"]}, "alpha": {"type": "number"},
        "finish": {"type": "string"}, "seed": {"type": "integer"}, "seconds": {"type": "number"},
        "iterations": {"type": "integer"}, "warm_start_version": {"type": ["integer", "null"]},
        "unseen_packbits_b64": {"type": ["string", "null"]},
        "blocked_m": {"type": "array", "items": {"type": "array", "items": {"type": "number"}},
                      "description": "discs [x, y, radius] planned around as obstacles (lost rovers)"},
    },
    "required": ["version", "vehicle_ids", "starts_m", "alpha", "seed", "iterations"],
}

PARAM_CHANGE: dict[str, Any] = {
    "title": "mtusp.ParamChange", "type": "object",
    "description": "An autopilot parameter the run's bridge set on a vehicle: its value before and after "
                   "(mtusp params restore puts `old` back).",
    "properties": {"vehicle": {"type": "string"}, "name": {"type": "string"}, "old": {"type": "number"},
                   "new": {"type": "number"}},
    "required": ["vehicle", "name", "old", "new"],
}


_JSON_TYPES = ((bool, "boolean"), (int, "integer"), (float, "number"), (str, "string"),
               (list, "array"), (tuple, "array"), (dict, "object"))


def _type_of(value: Any) -> list[str] | None:
    for cls, name in _JSON_TYPES:  # bool before int: bool is an int subclass
        if isinstance(value, cls):
            return ["number", "null"] if name == "integer" else [name, "null"]
    return None


def status_schema(example: dict[str, Any]) -> dict[str, Any]:
    """A JSON Schema for a vehicle's status channel, its properties typed from the first message.

    Integers are declared ``number`` (a field may be 3 in one message and 3.5 in the next) and
    every field may be null; fields that appear later are allowed too.
    """
    props: dict[str, Any] = {}
    for key, value in example.items():
        t = _type_of(value)
        props[str(key)] = {"type": t} if t else {}
    return {
        "title": "mtusp.FleetStatus",
        "description": "A rover's status as its bridge publishes it on mtusp/fleet/<vehicle>/status",
        "type": "object",
        "properties": props,
        "additionalProperties": True,
    }
