"""The JSON form of the live state (:mod:`fleet.liverecords`), as the web page reads it.

- :func:`snapshot_json`: ``{"type": "snapshot", "seq", "map", "vehicles", "rovers", "seen", "routes",
  "tracks", "plan_version", "plan_reason", "coverage", "log", "outcome"}``; the map's ``free`` is
  base64 of the grid's bits (``numpy.packbits``, row-major, row 0 the northern row) and ``seen``
  base64 of one byte a cell: 0 unseen, else the owner's index in ``vehicles`` plus 1.
- :func:`delta_json`: ``{"type": "delta", "seq", "vehicles", "rovers", "seen", "tracks",
  "plan_version", "plan_reason", "routes", "coverage", "log", "outcome"}``: only the rovers that
  changed, ``seen`` a flat list ``[cell, owner, cell, owner, ...]`` (cell = row * width + column),
  ``tracks`` per rover that moved ``{"from": i, "points": [...]}`` (its track from index i on), ``routes`` null unless the plan changed.

A rover is ``{"vehicle", "index", "state", "x_m", "y_m", "heading_deg", "mode", "armed",
"yaw_deg", "battery_pct", "battery_v", "reached", "waypoints", "progress", "plan_version", "radius_m",
"detail"}`` (its track and route travel apart); metres are rounded to the centimetre.
"""

from __future__ import annotations

import base64
import json

import numpy as np

from fleet.liverecords import LiveDelta, LiveSnapshot, LogLine, RoverView

__all__ = ["snapshot_json", "delta_json", "encode"]


def encode(message: dict) -> bytes:
    """One message as compact JSON bytes."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode()


def snapshot_json(s: LiveSnapshot) -> dict:
    m = s.map
    h, w = m.shape
    return {"type": "snapshot", "seq": s.seq,
            "map": {"width": w, "height": h, "resolution_m": m.resolution_m, "origin_m": list(m.origin_m),
                    "name": m.name, "free": base64.b64encode(np.packbits(m.free.ravel())).decode()},
            "vehicles": list(s.vehicles), "rovers": [rover_json(r) for r in s.rovers],
            "seen": base64.b64encode((s.seen_by.ravel() + 1).astype(np.uint8).tobytes()).decode(),
            "routes": _points_by_vehicle(s.routes), "tracks": {r.vehicle: _points(r.track) for r in s.rovers},
            **_common(s)}


def delta_json(d: LiveDelta) -> dict:
    return {"type": "delta", "seq": d.seq, "vehicles": list(d.vehicles), "rovers": [rover_json(r) for r in d.rovers],
            "seen": d.seen_cells.ravel().tolist(), "tracks": {v: {"from": i, "points": _points(p)} for v, i, p in d.tracks_added},
            "routes": _points_by_vehicle(d.routes) if d.plan_changed else None, "reset": d.reset, **_common(d)}


def _common(x: LiveSnapshot | LiveDelta) -> dict:
    return {"plan_version": x.plan_version, "plan_reason": x.plan_reason,
            "coverage": None if x.coverage is None else round(x.coverage, 4),
            "log": [_line(ln) for ln in x.log], "outcome": x.outcome}


def rover_json(r: RoverView) -> dict:
    return {"vehicle": r.vehicle, "index": r.index, "state": r.state.value, "x_m": _m(r.x_m), "y_m": _m(r.y_m),
            "heading_deg": None if r.heading_deg is None else round(r.heading_deg, 1),
            "yaw_deg": None if r.yaw_deg is None else round(r.yaw_deg, 1), "mode": r.mode,
            "armed": r.armed, "battery_pct": r.battery_pct, "battery_v": r.battery_v, "reached": r.reached,
            "waypoints": r.waypoints, "progress": round(r.progress, 4), "plan_version": r.plan_version,
            "radius_m": r.radius_m, "detail": r.detail}


def _line(ln: LogLine) -> dict:
    return {"time_ns": ln.time_ns, "kind": ln.kind, "text": ln.text}


def _m(v: float | None) -> float | None:
    return None if v is None else round(float(v), 2)


def _points(pts) -> list:
    return [[round(x, 2), round(y, 2)] for x, y in pts]


def _points_by_vehicle(items) -> dict:
    return {v: _points(p) for v, p in items}
