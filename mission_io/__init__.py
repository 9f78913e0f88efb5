"""The boundary to the outside world: plan <-> MAVLink missions, geodesy, mission files,
upload/download/verify over MAVLink 2, and MCAP logs (:mod:`mission_io.mcaplog`).

The names below are loaded on first use, so ``import mission_io`` stays light (pymavlink
is imported only by :mod:`mission_io.link` and :mod:`mission_io.protocol`).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "GeoFrame": "mission_io.geodesy",
    "parse_origin": "mission_io.geodesy",
    "Waypoint": "mission_io.items",
    "RawItem": "mission_io.items",
    "Mission": "mission_io.items",
    "plan_to_missions": "mission_io.convert",
    "write_qgc_plan": "mission_io.qgc_plan",
    "read_qgc_plan": "mission_io.qgc_plan",
    "write_wpl": "mission_io.wpl",
    "read_wpl": "mission_io.wpl",
    "MavLink": "mission_io.link",
    "Heartbeat": "mission_io.link",
    "load_signing_key": "mission_io.signing",
    "upload_mission": "mission_io.protocol",
    "download_mission": "mission_io.protocol",
    "clear_mission": "mission_io.protocol",
    "start_mission": "mission_io.protocol",
    "hold_if_driving": "mission_io.protocol",
    "VehicleParams": "mission_io.params",
    "apply_nav_settings": "mission_io.navsettings",
    "verify_mission": "mission_io.protocol",
    "UploadResult": "mission_io.protocol",
    "upload_fleet": "mission_io.upload_many",
    "MissionIOError": "mission_io.errors",
    "MissionInputError": "mission_io.errors",
    "MissionFileError": "mission_io.errors",
    "LinkError": "mission_io.errors",
    "NoHeartbeatError": "mission_io.errors",
    "NotReachedError": "mission_io.errors",
    "MissionError": "mission_io.errors",
    "MissionTimeoutError": "mission_io.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mission_io' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
