"""``QGC WPL 110`` waypoint files (Mission Planner / MAVProxy), one per vehicle.

One tab-separated line per item: ``seq current frame command p1 p2 p3 p4 lat lon alt
autocontinue``, latitude/longitude in degrees with 7 decimals (exactly the int * 1e7 of
MISSION_ITEM_INT), global frames written in their non-INT form as Mission Planner does.
For the ArduPilot flavour line 0 is the home. The flavour is not in the file: reading
takes it as an argument (default ArduPilot, the format's home).
"""

from __future__ import annotations

import math
from pathlib import Path

from mission_io.autopilot import autopilot_for
from mission_io.errors import MissionFileError
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour
from mission_io.items import (Mission, RawItem, Waypoint, deg_to_e7, e7_to_deg, float_frame,
                              int_frame, is_global)

__all__ = ["WPL_HEADER", "mission_to_wpl_text", "wpl_text_to_mission", "write_wpl", "read_wpl"]

WPL_HEADER = "QGC WPL 110"


def _num(value: float) -> str:
    if math.isnan(value):
        return "nan"
    return repr(float(value))


def mission_to_wpl_text(mission: Mission) -> str:
    lines = [WPL_HEADER]
    for item in mission.items:
        glob = is_global(item.frame)
        lat = f"{e7_to_deg(item.x):.7f}" if glob else str(item.x)
        lon = f"{e7_to_deg(item.y):.7f}" if glob else str(item.y)
        lines.append("\t".join([str(item.seq), str(item.current), str(float_frame(item.frame)),
                                str(item.command), _num(item.param1), _num(item.param2),
                                _num(item.param3), _num(item.param4), lat, lon, _num(item.z),
                                str(item.autocontinue)]))
    return "\n".join(lines) + "\n"


def wpl_text_to_mission(text: str, vehicle_id: str, flavour: Flavour = DEFAULT_FLAVOUR, where: str = "wpl") -> Mission:
    lines = text.splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        raise MissionFileError(f"{where}: first line is not {WPL_HEADER!r}")
    items: list[RawItem] = []
    home_at_seq0 = autopilot_for(flavour).home_at_seq0
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.startswith("#"):
            continue
        a = line.split()
        if len(a) != 12:
            raise MissionFileError(f"{where} line {n}: {len(a)} fields, a WPL 110 line has 12")
        try:
            seq, current, frame, command = int(a[0]), int(a[1]), int(a[2]), int(a[3])
            p = [float(v) for v in a[4:8]]
            glob = is_global(frame)
            x = deg_to_e7(float(a[8])) if glob else int(float(a[8]))
            y = deg_to_e7(float(a[9])) if glob else int(float(a[9]))
            z, autocontinue = float(a[10]), int(a[11])
        except ValueError:
            raise MissionFileError(f"{where} line {n}: a field is not a number") from None
        if seq != len(items):
            raise MissionFileError(f"{where} line {n}: seq {seq}, expected {len(items)}")
        # seq 0 of an ArduPilot file is the home, kept in its own (absolute) frame
        out_frame = frame if (home_at_seq0 and seq == 0) else int_frame(frame)
        items.append(RawItem(seq, out_frame, command, current, autocontinue, p[0], p[1], p[2], p[3], x, y, z))
    if not items:
        raise MissionFileError(f"{where}: no items")
    home_item = items[0]
    home = Waypoint(e7_to_deg(home_item.x), e7_to_deg(home_item.y)) if is_global(home_item.frame) else None
    return Mission(vehicle_id, flavour, tuple(items), home)


def write_wpl(mission: Mission, path: str | Path) -> Path:
    path = Path(path)
    try:
        path.write_text(mission_to_wpl_text(mission))
    except OSError as exc:
        raise MissionFileError(f"cannot write {path}: {exc.strerror}") from exc
    return path


def read_wpl(path: str | Path, vehicle_id: str | None = None, flavour: Flavour = DEFAULT_FLAVOUR) -> Mission:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise MissionFileError(f"cannot read {path}: {exc.strerror}") from exc
    return wpl_text_to_mission(text, vehicle_id or path.stem, flavour, str(path))
