"""Plan JSON (map metres) -> one :class:`~mission_io.items.Mission` per vehicle (WGS84).

Decisions (documented in docs/missions.md):

* ``waypoints[0]``, the start, is kept as the first waypoint of the mission. The rover is
  already there, so the autopilot reaches it at once; keeping it makes the waypoint
  numbering of the mission follow the plan's, lets a dwell at a surveillance point 0
  happen, and puts the rover on the planned route if it has drifted since planning.
  It is also the planned home (ArduPilot's seq 0).
* ``speed_m_s`` becomes one ``MAV_CMD_DO_CHANGE_SPEED`` before the first waypoint.
* ``dwell_s`` > 0 becomes the hold time (``param1``) of each surveillance waypoint.
* Altitudes: waypoints at 0 m relative to home (ground vehicles); the home item carries
  the frame origin's altitude ``frame.alt_m`` plus the tangent plane's rise there.
"""

from __future__ import annotations

import math
from typing import Any

from mission_io.errors import MissionInputError
from mission_io.geodesy import GeoFrame
from mission_io.items import FLAVOURS, Mission, Waypoint

__all__ = ["plan_to_missions", "validate_plan"]


def validate_plan(plan_json: Any) -> list[dict]:
    """Check the parts of the plan JSON this package reads; return its vehicles."""
    if not isinstance(plan_json, dict):
        raise MissionInputError(f"plan JSON must be an object, got {type(plan_json).__name__}")
    vehicles = plan_json.get("vehicles")
    if not isinstance(vehicles, list) or not vehicles:
        raise MissionInputError("plan JSON 'vehicles' must be a non-empty list")
    seen: set[str] = set()
    for k, vehicle in enumerate(vehicles):
        if not isinstance(vehicle, dict):
            raise MissionInputError(f"plan vehicles[{k}] is not an object")
        vid = vehicle.get("id")
        if not isinstance(vid, str) or not vid:
            raise MissionInputError(f"plan vehicles[{k}].id={vid!r} must be a non-empty string")
        if vid in seen:
            raise MissionInputError(f"plan vehicle id {vid!r} appears twice")
        seen.add(vid)
        wps = vehicle.get("waypoints")
        if not isinstance(wps, list) or not wps:
            raise MissionInputError(f"plan vehicle {vid}: 'waypoints' must be a non-empty list")
        for i, p in enumerate(wps):
            if (not isinstance(p, (list, tuple)) or len(p) != 2
                    or not all(isinstance(c, (int, float)) and math.isfinite(c) for c in p)):
                raise MissionInputError(f"plan vehicle {vid}: waypoints[{i}]={p!r} is not [x, y] in metres")
        surv = vehicle.get("surveillance", [])
        if not isinstance(surv, list):
            raise MissionInputError(f"plan vehicle {vid}: 'surveillance' must be a list")
        for s in surv:
            if not isinstance(s, int) or isinstance(s, bool) or not 0 <= s < len(wps):
                raise MissionInputError(
                    f"plan vehicle {vid}: surveillance index {s!r} outside 0..{len(wps) - 1}")
    return vehicles


def plan_to_missions(plan_json: dict, frame: GeoFrame, flavour: str = "ardupilot",
                     speed_m_s: float | None = None, dwell_s: float = 0.0) -> dict[str, Mission]:
    """Each vehicle's waypoint polyline -> its mission, keyed by vehicle id (plan order)."""
    if flavour not in FLAVOURS:
        raise MissionInputError(f"flavour={flavour!r} is not one of {FLAVOURS}")
    if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise MissionInputError(f"speed_m_s={speed_m_s} must be > 0 or None")
    if not (math.isfinite(dwell_s) and dwell_s >= 0):
        raise MissionInputError(f"dwell_s={dwell_s} must be >= 0")
    missions: dict[str, Mission] = {}
    for vehicle in validate_plan(plan_json):
        xy = vehicle["waypoints"]
        surv = set(vehicle.get("surveillance", []))
        lat, lon, _ = frame.to_wgs84([p[0] for p in xy], [p[1] for p in xy])
        _, _, home_alt = frame.to_wgs84(float(xy[0][0]), float(xy[0][1]))
        waypoints = [
            Waypoint(float(lat[i]), float(lon[i]), 0.0,
                     speed_m_s if i == 0 else None,
                     float(dwell_s) if i in surv else 0.0)
            for i in range(len(xy))
        ]
        home = Waypoint(float(lat[0]), float(lon[0]))
        missions[vehicle["id"]] = Mission.from_waypoints(vehicle["id"], waypoints, flavour, home,
                                                       round(float(home_alt), 3))
    return missions
