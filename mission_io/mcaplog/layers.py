"""The live layers of a run as Foxglove well-known messages in the map frame: pure functions.

Each function turns plain inputs (the occupancy grid, the seen cells, a rover's pose, the plan
document, an event) into :class:`LayerMessage` records (topic, JSON Schema, JSON message); the
run log (:class:`~.writer.RunLog`) and the live Foxglove server (:mod:`fleet.foxlive`) write
the same records, so a recorded run opened in Foxglove looks like the live view. Topics:

- ``/map/occupancy`` ``foxglove.Grid`` (``value``: 0 free, 100 blocked) and ``/seen``
  ``foxglove.Grid`` (``value``: 0 not to be seen, 1 still to see, 2 seen);
- ``/scene/rovers`` ``foxglove.SceneUpdate`` (one entity ``rover/<id>`` per rover: footprint
  cube, heading arrow, label) and ``/scene/routes`` (one ``route/<id>`` per rover of the plan,
  the previous plan's routes deleted first);
- ``/fleet/<id>/pose`` ``foxglove.PoseInFrame`` and ``/tf`` ``foxglove.FrameTransform``
  (``map`` -> ``<id>``); ``/log`` ``foxglove.Log`` for events.

Frame: ``map`` is the plan's metric ENU frame (x east, y north, metres). Grid rows in Foxglove
run along +y from the grid's pose, so row 0 of the message is the map's south row (the planner's
row 0 is the north row): :func:`grid_cells` undoes that.
"""

from __future__ import annotations

import base64
import math
import zlib
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from mtusp.document import Plan

from . import foxschemas, topics
from .errors import LogArgumentTypeError, LogError

FREE, BLOCKED = 0, 100
SEEN_Z_M = 0.02  # the seen grid just above the map grid, so the two do not flicker in a 3D view
NOT_TARGET, TO_SEE, SEEN = 0, 1, 2
_UINT8 = 1  # foxglove.NumericType.UINT8
_LEVEL_INFO, _LEVEL_WARNING, _LEVEL_ERROR = 2, 3, 4
_WARN_WORDS = ("lost", "dropout", "stall", "fail", "abort", "breach", "deadlock", "unreachable")
_PALETTE = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
            (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


@dataclass(frozen=True)
class LayerMessage:
    """One message of a layer: its topic, the JSON Schema of its channel and the JSON message."""

    topic: str
    schema: Mapping[str, Any]
    message: dict[str, Any]


@dataclass(frozen=True)
class RoverPose:
    """Where a rover is in the map frame: ``yaw_deg`` its heading there, counter-clockwise from the x
    axis (None: unknown, drawn along x; :func:`map_yaw_deg` from a compass heading), ``body_m`` the
    footprint's side and ``label`` a short state text drawn above it."""

    vehicle: str
    x_m: float
    y_m: float
    yaw_deg: float | None = None
    body_m: float = 0.6
    label: str = ""

    @property
    def yaw_rad(self) -> float:
        return 0.0 if self.yaw_deg is None else math.radians(float(self.yaw_deg))


def map_yaw_deg(heading_deg: float | None, bearing_deg: float = 90.0) -> float | None:
    """The map-frame yaw of a compass heading (clockwise from north, MAVLink's), the map's x axis
    pointing at compass bearing ``bearing_deg`` (``GeoFrame.bearing_deg``; 90: east)."""
    return None if heading_deg is None else (float(bearing_deg) - float(heading_deg)) % 360.0


def layer_channels(vehicles: Sequence[str] = ()) -> dict[str, Mapping[str, Any]]:
    """Every layer topic (the per-vehicle ones of ``vehicles``) and its JSON Schema: what a live server
    advertises before its first client comes."""
    channels: dict[str, Mapping[str, Any]] = {
        topics.MAP_OCCUPANCY: foxschemas.GRID, topics.SEEN: foxschemas.GRID,
        topics.SCENE_ROUTES: foxschemas.SCENE_UPDATE, topics.SCENE_ROVERS: foxschemas.SCENE_UPDATE,
        topics.TF: foxschemas.FRAME_TRANSFORM, topics.LOG: foxschemas.LOG}
    channels.update({topics.pose(v): foxschemas.POSE_IN_FRAME for v in vehicles})
    return channels


def stamp(t_ns: int) -> dict[str, int]:
    """A Foxglove ``time``."""
    t = int(t_ns)
    return {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}


def _quat(yaw_rad: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw_rad / 2.0), "w": math.cos(yaw_rad / 2.0)}


def _pose(x: float, y: float, z: float = 0.0, yaw_rad: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)}, "orientation": _quat(yaw_rad)}


def vehicle_color(vehicle: str, alpha: float = 1.0) -> dict[str, float]:
    """A stable colour per vehicle id (the same in every run and view)."""
    r, g, b = _PALETTE[zlib.crc32(vehicle.encode()) % len(_PALETTE)]
    return {"r": r, "g": g, "b": b, "a": float(alpha)}


def _grid(topic: str, values: np.ndarray, resolution_m: float, origin_m: tuple[float, float],
          t_ns: int, z_m: float = 0.0) -> LayerMessage:
    if values.ndim != 2:
        raise LogArgumentTypeError(f"grid for {topic} of shape {values.shape} not understood: a 2-D array expected")
    if not resolution_m > 0:
        raise LogError(f"grid resolution_m={resolution_m!r} not understood: > 0 expected")
    rows = np.ascontiguousarray(np.flipud(values).astype(np.uint8))  # message row 0 = the south row
    msg = {"timestamp": stamp(t_ns), "frame_id": topics.MAP_FRAME,
           "pose": _pose(origin_m[0], origin_m[1], z_m), "column_count": int(rows.shape[1]),
           "cell_size": {"x": float(resolution_m), "y": float(resolution_m)},
           "row_stride": int(rows.shape[1]), "cell_stride": 1,
           "fields": [{"name": "value", "offset": 0, "type": _UINT8}],
           "data": base64.b64encode(rows.tobytes()).decode("ascii")}
    return LayerMessage(topic, foxschemas.GRID, msg)


def map_layer(free: np.ndarray, resolution_m: float, origin_m: tuple[float, float], t_ns: int) -> LayerMessage:
    """The occupancy grid (``free[r, c]``, row 0 north) on ``/map/occupancy``: 0 free, 100 blocked."""
    free = np.asarray(free, dtype=bool)
    return _grid(topics.MAP_OCCUPANCY, np.where(free, FREE, BLOCKED), resolution_m, origin_m, t_ns)


def seen_layer(seen: np.ndarray, target: np.ndarray, resolution_m: float, origin_m: tuple[float, float],
               t_ns: int) -> LayerMessage:
    """The cells seen so far on ``/seen``: 2 seen, 1 a target cell still to see, 0 neither."""
    seen, target = np.asarray(seen, dtype=bool), np.asarray(target, dtype=bool)
    if seen.shape != target.shape:
        raise LogError(f"seen cells of shape {seen.shape} and target of shape {target.shape} differ")
    values = np.where(seen, SEEN, np.where(target, TO_SEE, NOT_TARGET))
    return _grid(topics.SEEN, values, resolution_m, origin_m, t_ns, SEEN_Z_M)


def grid_cells(message: Mapping[str, Any]) -> np.ndarray:
    """The ``value`` cells of a ``foxglove.Grid`` message of these layers, row 0 north (the inverse of
    :func:`map_layer` and :func:`seen_layer`)."""
    try:
        cols, stride = int(message["column_count"]), int(message["row_stride"])
        data = np.frombuffer(base64.b64decode(message["data"], validate=True), dtype=np.uint8)
    except (KeyError, TypeError, ValueError) as exc:
        raise LogError(f"grid message not understood: {exc}") from None
    if cols <= 0 or stride < cols or len(data) % stride:
        raise LogError(f"grid message not understood: {len(data)} bytes, {cols} columns, row stride {stride}")
    return np.flipud(data.reshape(-1, stride)[:, :cols])


def _entity(entity_id: str, t_ns: int, **primitives: list[dict[str, Any]]) -> dict[str, Any]:
    ent: dict[str, Any] = {"timestamp": stamp(t_ns), "frame_id": topics.MAP_FRAME, "id": entity_id,
                           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": []}
    ent.update({name: primitives.get(name, []) for name in _PRIMITIVES})
    return ent


def rover_entity(pose: RoverPose, t_ns: int) -> dict[str, Any]:
    """A rover's footprint (a flat cube turned to its heading), heading arrow and label."""
    yaw, side = pose.yaw_rad, max(float(pose.body_m), 0.1)
    color = vehicle_color(pose.vehicle)
    cube = {"pose": _pose(pose.x_m, pose.y_m, 0.15 * side, yaw),
            "size": {"x": side, "y": 0.7 * side, "z": 0.3 * side}, "color": color}
    arrow = {"pose": _pose(pose.x_m, pose.y_m, 0.35 * side, yaw), "shaft_length": 0.8 * side,
             "shaft_diameter": 0.12 * side, "head_length": 0.35 * side, "head_diameter": 0.3 * side,
             "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0}}
    text = {"pose": _pose(pose.x_m, pose.y_m, 1.2 * side), "billboard": True, "font_size": 14.0,
            "scale_invariant": True, "color": color, "text": f"{pose.vehicle} {pose.label}".strip()}
    return _entity(f"rover/{pose.vehicle}", t_ns, cubes=[cube], arrows=[arrow], texts=[text])


def rover_layers(pose: RoverPose, t_ns: int) -> tuple[LayerMessage, ...]:
    """A rover's pose: its body on ``/scene/rovers``, ``/fleet/<id>/pose`` and the ``map`` -> ``<id>``
    transform on ``/tf``."""
    if not (math.isfinite(pose.x_m) and math.isfinite(pose.y_m)):
        raise LogError(f"{pose.vehicle}: position ({pose.x_m}, {pose.y_m}) not understood: finite metres expected")
    scene = {"deletions": [], "entities": [rover_entity(pose, t_ns)]}
    in_frame = {"timestamp": stamp(t_ns), "frame_id": topics.MAP_FRAME, "pose": _pose(pose.x_m, pose.y_m, 0.0,
                                                                                        pose.yaw_rad)}
    tf = {"timestamp": stamp(t_ns), "parent_frame_id": topics.MAP_FRAME, "child_frame_id": pose.vehicle,
          "translation": {"x": float(pose.x_m), "y": float(pose.y_m), "z": 0.0}, "rotation": _quat(pose.yaw_rad)}
    return (LayerMessage(topics.SCENE_ROVERS, foxschemas.SCENE_UPDATE, scene),
            LayerMessage(topics.pose(pose.vehicle), foxschemas.POSE_IN_FRAME, in_frame),
            LayerMessage(topics.TF, foxschemas.FRAME_TRANSFORM, tf))


def plan_routes(plan: Plan) -> tuple[tuple[str, np.ndarray], ...]:
    """Each vehicle's waypoints of the plan document, for :func:`routes_layer`."""
    if not isinstance(plan, Plan):
        raise LogArgumentTypeError(f"plan of type {type(plan).__name__} not understood: an mtusp.document.Plan expected")
    return tuple((v.id, np.asarray(v.waypoints, dtype=float)) for v in plan.vehicles)


def plan_views(plan: Plan) -> dict[str, tuple[int, ...]]:
    """Each vehicle's viewpoints (indices into its waypoints) of the plan document."""
    return {v.id: tuple(v.surveillance) for v in plan.vehicles}


def routes_layer(routes: Sequence[tuple[str, Any]], version: int | None, t_ns: int,
                 views: Mapping[str, Sequence[int]] | None = None, line_m: float = 0.15) -> LayerMessage:
    """Each vehicle's route (``(vehicle, [[x, y], ...])`` in the map frame) as a line in its colour, its
    viewpoints (``views``: indices into the route) as small spheres; the routes drawn before are
    deleted first (a replan replaces them all)."""
    entities = []
    for vid, waypoints in routes:
        xy = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        pts = [{"x": float(x), "y": float(y), "z": 0.05} for x, y in xy]
        line = {"type": 0, "pose": _pose(0.0, 0.0), "thickness": float(line_m), "scale_invariant": False,
                "points": pts, "color": vehicle_color(vid, 0.9), "colors": [], "indices": []}
        size = {"x": 3 * line_m, "y": 3 * line_m, "z": 3 * line_m}
        spheres = [{"pose": _pose(pts[i]["x"], pts[i]["y"], 0.05), "size": size, "color": vehicle_color(vid)}
                   for i in (views or {}).get(vid, ()) if 0 <= i < len(pts)]
        entities.append(_entity(f"route/{vid}", t_ns, lines=[line], spheres=spheres))
        if version is not None:
            entities[-1]["metadata"] = [{"key": "plan_version", "value": str(int(version))}]
    deletion = {"timestamp": stamp(t_ns), "type": 1, "id": ""}  # ALL: the previous plan's routes
    return LayerMessage(topics.SCENE_ROUTES, foxschemas.SCENE_UPDATE, {"deletions": [deletion], "entities": entities})


def event_level(kind: str) -> int:
    """The ``foxglove.LogLevel`` of an event kind: losses and failures warn, errors are errors."""
    if "error" in kind:
        return _LEVEL_ERROR
    return _LEVEL_WARNING if any(w in kind for w in _WARN_WORDS) else _LEVEL_INFO


def log_layer(message: str, level: int, name: str, t_ns: int) -> LayerMessage:
    """One ``foxglove.Log`` line on ``/log``."""
    msg = {"timestamp": stamp(t_ns), "level": int(level), "message": str(message), "name": str(name),
           "file": "", "line": 0}
    return LayerMessage(topics.LOG, foxschemas.LOG, msg)


def event_layer(kind: str, t_ns: int, fields: Mapping[str, Any]) -> LayerMessage:
    """An event (its kind and JSON fields) as one log line (``name`` is the vehicle, or ``fleet``)."""
    vehicle = fields.get("vehicle")
    rest = " ".join(f"{k}={_short(v)}" for k, v in fields.items() if k != "vehicle")
    return log_layer(f"{kind} {rest}".strip(), event_level(kind), str(vehicle) if vehicle else "fleet", t_ns)


def _short(value: Any, limit: int = 80) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."
