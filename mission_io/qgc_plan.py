"""QGroundControl ``.plan`` files (JSON, ``fileType`` "Plan"), one per vehicle.

As QGroundControl writes them: mission items without the home, which is
``plannedHomePosition`` (ArduPilot's seq 0 is made from it on upload); global items in the
non-INT frame with latitude/longitude in degrees as ``params[4]``/``params[5]``; NaN params
as ``null``; ``cruiseSpeed`` and ``hoverSpeed`` are the speed of the mission's first
DO_CHANGE_SPEED (QGroundControl's own 2 and 0 when it has none). Reading gives back exactly the :class:`~mission_io.items.Mission` written
(``*_INT`` frames, degrees * 1e7); ``mtusp`` keeps the vehicle id under ``"mtusp"``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mission_io.autopilot import AUTOPILOTS, autopilot_for
from mission_io.errors import MissionFileError, MissionInputError
from mission_io.flavour import Flavour
from mission_io.items import (MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, Mission, RawItem,
                              Waypoint, deg_to_e7, e7_to_deg, float_frame, int_frame, is_global)

__all__ = ["mission_to_plan_dict", "plan_dict_to_mission", "write_qgc_plan", "read_qgc_plan",
           "FIRMWARE_TYPES", "MAV_TYPE_GROUND_ROVER"]

FIRMWARE_TYPES = {a.flavour: a.heartbeat_autopilot for a in AUTOPILOTS.values()}  # QGC's firmwareType: MAV_AUTOPILOT
OTHER_FIRMWARE = Flavour.PX4
"""How a plan of another firmware (QGC's generic) is read: as it stands, no home item in front."""
MAV_TYPE_GROUND_ROVER = 10
_ALT_MODE_RELATIVE = 1
QGC_DEFAULT_CRUISE_M_S = 2  # what QGroundControl writes when nothing says the speed


def mission_speed_m_s(mission: Mission) -> float | None:
    """The ground speed the mission's first MAV_CMD_DO_CHANGE_SPEED sets (None: it sets none)."""
    for item in mission.items:
        if item.command == MAV_CMD_DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0:
            return float(item.param2)
    return None


def _param(value: float) -> float | None:
    return None if math.isnan(value) else value


def _unparam(value: Any, where: str) -> float:
    if value is None:
        return math.nan
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise MissionFileError(f"{where}: param {value!r} is not a number")
    return float(value)


def mission_to_plan_dict(mission: Mission) -> dict:
    home_z = 0.0
    items = list(mission.items)
    if autopilot_for(mission.flavour).home_at_seq0 and items:
        home_item, items = items[0], items[1:]
        home_lat, home_lon, home_z = e7_to_deg(home_item.x), e7_to_deg(home_item.y), home_item.z
    elif mission.home is not None:
        home_lat, home_lon = mission.home.latitude_deg, mission.home.longitude_deg
        home_z = mission.home_alt_m  # PX4 has no home item: the planned home's altitude, as for ArduPilot
    else:
        home_lat = home_lon = 0.0
    out_items = []
    for k, item in enumerate(items):
        glob = is_global(item.frame)
        params = [_param(item.param1), _param(item.param2), _param(item.param3), _param(item.param4),
                  e7_to_deg(item.x) if glob else float(item.x),
                  e7_to_deg(item.y) if glob else float(item.y), float(item.z)]
        entry = {"type": "SimpleItem", "autoContinue": bool(item.autocontinue), "command": item.command,
                 "doJumpId": k + 1, "frame": float_frame(item.frame), "params": params}
        if glob:
            entry.update({"Altitude": float(item.z), "AltitudeMode": _ALT_MODE_RELATIVE,
                          "AMSLAltAboveTerrain": None})
        out_items.append(entry)
    speed = mission_speed_m_s(mission)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "mtusp",
        "mtusp": {"vehicle_id": mission.vehicle_id, "flavour": mission.flavour},
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_TYPES[mission.flavour],
            "vehicleType": MAV_TYPE_GROUND_ROVER,
            "globalPlanAltitudeMode": _ALT_MODE_RELATIVE,
            "cruiseSpeed": speed if speed is not None else QGC_DEFAULT_CRUISE_M_S,
            "hoverSpeed": speed if speed is not None else 0,
            "items": out_items,
            "plannedHomePosition": [home_lat, home_lon, float(home_z)],
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def plan_dict_to_mission(doc: Any, vehicle_id: str | None = None, where: str = "plan") -> Mission:
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError(f"{where}: not a QGroundControl plan (fileType != 'Plan')")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionFileError(f"{where}: no mission.items list")
    firmware = mission.get("firmwareType")
    flavours = {v: k for k, v in FIRMWARE_TYPES.items()}
    meta = doc.get("mtusp") if isinstance(doc.get("mtusp"), dict) else {}
    try:
        flavour = Flavour(meta.get("flavour") or flavours.get(firmware, OTHER_FIRMWARE))
    except MissionInputError as exc:
        raise MissionFileError(f"{where}: mtusp.{exc}") from None
    vid = vehicle_id or meta.get("vehicle_id") or Path(where).stem
    home_pos = mission.get("plannedHomePosition")
    if (not isinstance(home_pos, list) or len(home_pos) != 3
            or not all(isinstance(v, (int, float)) for v in home_pos)):
        raise MissionFileError(f"{where}: plannedHomePosition {home_pos!r} is not [lat, lon, alt]")
    items: list[RawItem] = []
    if autopilot_for(flavour).home_at_seq0:
        items.append(RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT,
                             x=deg_to_e7(home_pos[0]), y=deg_to_e7(home_pos[1]), z=float(home_pos[2])))
    for k, entry in enumerate(mission["items"]):
        at = f"{where}: mission.items[{k}]"
        if not isinstance(entry, dict) or entry.get("type") != "SimpleItem":
            raise MissionFileError(f"{at}: only SimpleItem is supported, got {entry.get('type') if isinstance(entry, dict) else entry!r}")
        params = entry.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{at}: params must be a list of 7")
        try:
            frame, command = int(entry["frame"]), int(entry["command"])
        except (KeyError, TypeError, ValueError):
            raise MissionFileError(f"{at}: frame/command missing or not integers") from None
        p = [_unparam(v, at) for v in params]
        glob = is_global(frame)
        items.append(RawItem(seq=len(items), frame=int_frame(frame), command=command, current=0,
                             autocontinue=1 if entry.get("autoContinue", True) else 0,
                             param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                             x=deg_to_e7(p[4]) if glob else int(p[4]),
                             y=deg_to_e7(p[5]) if glob else int(p[5]), z=p[6]))
    home = Waypoint(float(home_pos[0]), float(home_pos[1]))
    return Mission(vid, flavour, tuple(items), home)


def geofence_dicts(fence: tuple | list = (), rally: tuple | list = ()) -> tuple[dict, dict]:
    """QGC's ``geoFence`` and ``rallyPoints`` sections from fence and rally items
    (:mod:`mission_io.fence`: polygon vertices in runs of ``param1``, circles, rally points)."""
    from mission_io.fence import CMD_CIRCLE_EXCLUSION, CMD_CIRCLE_INCLUSION, CMD_POLY_INCLUSION

    polygons, circles, k = [], [], 0
    fence = list(fence)
    while k < len(fence):
        item = fence[k]
        inclusion = item.command in (CMD_POLY_INCLUSION, CMD_CIRCLE_INCLUSION)
        if item.command in (CMD_CIRCLE_INCLUSION, CMD_CIRCLE_EXCLUSION):
            circles.append({"circle": {"center": [e7_to_deg(item.x), e7_to_deg(item.y)], "radius": item.param1},
                            "inclusion": inclusion, "version": 1})
            k += 1
            continue
        n = max(int(item.param1), 1)
        polygons.append({"inclusion": inclusion, "version": 1,
                         "polygon": [[e7_to_deg(v.x), e7_to_deg(v.y)] for v in fence[k:k + n]]})
        k += n
    points = [[e7_to_deg(r.x), e7_to_deg(r.y), float(r.z)] for r in rally]
    return ({"circles": circles, "polygons": polygons, "version": 2}, {"points": points, "version": 2})


def write_qgc_plan(mission: Mission, path: str | Path, fence: tuple | list = (), rally: tuple | list = ()) -> Path:
    """The mission as a QGC ``.plan`` file, with the vehicle's fence and rally points where given."""
    path = Path(path)
    doc = mission_to_plan_dict(mission)
    doc["geoFence"], doc["rallyPoints"] = geofence_dicts(fence, rally)
    try:
        path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    except OSError as exc:
        raise MissionFileError(f"cannot write {path}: {exc.strerror}") from exc
    return path


def read_qgc_plan(path: str | Path, vehicle_id: str | None = None) -> Mission:
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except OSError as exc:
        raise MissionFileError(f"cannot read {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from exc
    return plan_dict_to_mission(doc, vehicle_id, str(path))
