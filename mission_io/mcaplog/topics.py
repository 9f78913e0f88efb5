"""Every topic name of an mtusp run log, in one place.

Fixed topics are constants; per-vehicle topics are built by :func:`status`, :func:`fix`
and :func:`mavlink` (and :func:`pose`) and read back by :func:`parse`. The vehicle-id rule (one chunk of a
topic and of a Zenoh key: letters, digits, ``_``, ``-``) is the plan document's
(:func:`mtusp.document.check_vehicle_id`, raising :class:`LogError` here). Nothing else spells a topic name or
matches one with a regex.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from mtusp.document import check_vehicle_id, is_vehicle_id

from .errors import LogError

PLAN = "/plan"
PLAN_GEOJSON = "/plan/geojson"
PLAN_REQUEST = "/plan/request"   # what the planner was given for each plan (fleet.reproduce)
EVENTS = "/events"
MAP = "/map"
MAP_GRID = "/map/grid"           # the occupancy grid the fleet plans on (fleet.reproduce)
COVER = "/cover"
PARAMS = "/params"               # every autopilot parameter the run changed: vehicle, name, old, new
# The live layers (mission_io.mcaplog.layers: Foxglove well-known messages in the map frame)
MAP_FRAME = "map"                # the map frame every layer is drawn in (metric ENU, docs/plan-format.md)
MAP_OCCUPANCY = "/map/occupancy"  # foxglove.Grid: 0 free, 100 blocked
SEEN = "/seen"                   # foxglove.Grid: 0 not to be seen, 1 still to see, 2 seen
SCENE_ROVERS = "/scene/rovers"   # foxglove.SceneUpdate: each rover's footprint, heading and label
SCENE_ROUTES = "/scene/routes"   # foxglove.SceneUpdate: each rover's route of the current plan
TF = "/tf"                       # foxglove.FrameTransform: map -> <vehicle>
LOG = "/log"                     # foxglove.Log: the events as lines


class TopicKind(StrEnum):
    """The per-vehicle topics (a member equals its string)."""

    STATUS = "status"
    FIX = "fix"
    MAVLINK = "mavlink"
    POSE = "pose"


STATUS, FIX, MAVLINK, POSE = TopicKind.STATUS, TopicKind.FIX, TopicKind.MAVLINK, TopicKind.POSE
# Per-vehicle topics: (prefix, suffix) around the vehicle id.
_PER_VEHICLE = {STATUS: ("/fleet/", "/status"), FIX: ("/fleet/", "/fix"), MAVLINK: ("/mavlink/", ""),
                POSE: ("/fleet/", "/pose")}

ALL_STATUS = "/fleet/*/status"
ALL_FIX = "/fleet/*/fix"
ALL_MAVLINK = "/mavlink/*"
ALL_POSE = "/fleet/*/pose"


def check_vehicle(vehicle: str) -> str:
    """Return ``vehicle`` if it can be a topic and Zenoh key segment, else raise LogError."""
    return check_vehicle_id(vehicle, LogError)


def _per_vehicle(kind: TopicKind, vehicle: str) -> str:
    prefix, suffix = _PER_VEHICLE[kind]
    return f"{prefix}{check_vehicle(vehicle)}{suffix}"


def status(vehicle: str) -> str:
    """``/fleet/<vehicle>/status``: the bridge's status records."""
    return _per_vehicle(STATUS, vehicle)


def fix(vehicle: str) -> str:
    """``/fleet/<vehicle>/fix``: positions as ``foxglove.LocationFix``."""
    return _per_vehicle(FIX, vehicle)


def pose(vehicle: str) -> str:
    """``/fleet/<vehicle>/pose``: the rover's pose in the map frame as ``foxglove.PoseInFrame``."""
    return _per_vehicle(POSE, vehicle)


def mavlink(vehicle: str) -> str:
    """``/mavlink/<vehicle>``: raw MAVLink frames."""
    return _per_vehicle(MAVLINK, vehicle)


@dataclass(frozen=True)
class VehicleTopic:
    """A per-vehicle topic read back: its ``kind`` (STATUS, FIX or MAVLINK) and the vehicle id."""

    kind: TopicKind
    vehicle: str


def parse(topic: str) -> VehicleTopic | None:
    """The kind and vehicle of a per-vehicle topic; None for any other topic (``/plan``, ``/map`` ...)."""
    for kind, (prefix, suffix) in _PER_VEHICLE.items():
        if topic.startswith(prefix) and topic.endswith(suffix):
            vehicle = topic[len(prefix):len(topic) - len(suffix)]
            if is_vehicle_id(vehicle):
                return VehicleTopic(kind, vehicle)
    return None


def vehicle_of(topic: str) -> str | None:
    """The vehicle a per-vehicle topic belongs to, or None for /plan, /events, /map..."""
    parsed = parse(topic)
    return parsed.vehicle if parsed else None
