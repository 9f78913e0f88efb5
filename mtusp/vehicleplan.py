"""One vehicle's path in the plan document (:class:`VehiclePlan`): waypoints, viewpoints, timing and
reversed legs, checked as they are made and as they are read from JSON."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mtusp.planfields import (PlanDocumentError, check_plan_vehicle_id, is_int, is_number, json_object, number,
                              refuse_unknown, require)


@dataclass(frozen=True, kw_only=True, eq=False)
class VehiclePlan:
    """One vehicle's path in map-frame metres.

    ``waypoints[0]`` is its start; consecutive waypoints are joined by straight segments;
    ``surveillance`` indexes the waypoints chosen as viewpoints. A timed route (:mod:`mtusp.timing`)
    has ``times_s``, the arrival time at each waypoint in seconds from the plan's start (0 at the
    start), and may have ``holds_s``, the seconds it waits at each waypoint after arriving
    (``holds_s[0]``: its departure offset); None means untimed, and no holds. ``reverse`` lists, in
    increasing order, the waypoints a car reaches driving backwards (the leg from the waypoint
    before is driven in reverse; never the start).
    """

    id: str
    waypoints: np.ndarray
    surveillance: tuple[int, ...] = ()
    times_s: tuple[float, ...] | None = None
    holds_s: tuple[float, ...] | None = None
    reverse: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        check_plan_vehicle_id(self.id)
        try:
            wps = np.array(self.waypoints, dtype=float)
        except (TypeError, ValueError):
            raise PlanDocumentError("waypoints", "must be [[x, y], ...] in metres") from None
        if wps.size == 0:
            raise PlanDocumentError("waypoints", "is empty: the start, at least, must be there")
        if wps.ndim != 2 or wps.shape[1] != 2:
            raise PlanDocumentError("waypoints", f"must be [[x, y], ...] in metres, got shape {wps.shape}")
        bad = np.flatnonzero(~np.isfinite(wps).all(axis=1))
        if len(bad):
            raise PlanDocumentError(f"waypoints[{bad[0]}]", f"{wps[bad[0]].tolist()} is not finite")
        wps.setflags(write=False)
        object.__setattr__(self, "waypoints", wps)
        surv = tuple(self.surveillance)
        for k, i in enumerate(surv):
            if not is_int(i) or not 0 <= i < len(wps):
                raise PlanDocumentError(f"surveillance[{k}]", f"{i!r} is not a waypoint index 0..{len(wps) - 1}")
        object.__setattr__(self, "surveillance", tuple(int(i) for i in surv))
        rev = tuple(self.reverse)
        for k, i in enumerate(rev):
            if not is_int(i) or not 1 <= i < len(wps) or (k and i <= rev[k - 1]):
                raise PlanDocumentError(f"reverse[{k}]", f"{i!r} is not a waypoint index 1..{len(wps) - 1} "
                                                         "greater than the one before")
        object.__setattr__(self, "reverse", tuple(int(i) for i in rev))
        for name in ("times_s", "holds_s"):
            object.__setattr__(self, name, _timing(getattr(self, name), name, len(wps)))
        if self.holds_s is not None:
            if self.times_s is None:
                raise PlanDocumentError("holds_s", "needs times_s (holds belong to a timed route)")
            t, h = np.asarray(self.times_s), np.asarray(self.holds_s)
            late = np.flatnonzero(t[1:] < t[:-1] + h[:-1] - 1e-6) + 1
            if len(late):
                raise PlanDocumentError(f"times_s[{late[0]}]", "is before the departure from the waypoint before "
                                                               "(arrival + hold)")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, VehiclePlan):
            return NotImplemented
        return (self.id == other.id and self.surveillance == other.surveillance
                and np.array_equal(self.waypoints, other.waypoints)
                and self.times_s == other.times_s and self.holds_s == other.holds_s
                and self.reverse == other.reverse)

    __hash__ = None  # type: ignore[assignment]

    @property
    def length_m(self) -> float:
        """Length of the polyline through the waypoints."""
        if len(self.waypoints) < 2:
            return 0.0
        return float(np.hypot(*np.diff(self.waypoints, axis=0).T).sum())

    @property
    def finish_s(self) -> float | None:
        """When the route ends (arrival at its last waypoint, plus any hold there); None if untimed."""
        if self.times_s is None:
            return None
        return self.times_s[-1] + (self.holds_s[-1] if self.holds_s is not None else 0.0)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id,
                               "waypoints": [[round(float(x), 6), round(float(y), 6)] for x, y in self.waypoints],
                               "surveillance": list(self.surveillance)}
        if self.times_s is not None:
            out["times_s"] = [round(t, 6) for t in self.times_s]
        if self.holds_s is not None and any(h > 0 for h in self.holds_s):
            out["holds_s"] = [round(h, 6) for h in self.holds_s]
        if self.reverse:
            out["reverse"] = list(self.reverse)
        return out

    @staticmethod
    def from_json(data: object) -> "VehiclePlan":
        data = json_object(data, "")
        require(data, ("id", "waypoints"), "")
        refuse_unknown(data, ("id", "waypoints", "surveillance", "times_s", "holds_s", "reverse"), "")
        vid = data["id"]
        check_plan_vehicle_id(vid)
        wps = data["waypoints"]
        if not isinstance(wps, list) or not wps:
            raise PlanDocumentError("waypoints", "must be a non-empty list of [x, y] in metres")
        for i, p in enumerate(wps):
            if not (isinstance(p, list) and len(p) == 2 and all(is_number(c) for c in p)):
                raise PlanDocumentError(f"waypoints[{i}]", f"{p!r} is not [x, y] in metres")
        surv = data.get("surveillance", [])
        if not isinstance(surv, list):
            raise PlanDocumentError("surveillance", f"must be a list of waypoint indexes, not {type(surv).__name__}")
        timing = {}
        for key in ("times_s", "holds_s"):
            if key in data:
                if not isinstance(data[key], list):
                    raise PlanDocumentError(key, f"must be a list of seconds, one per waypoint, not "
                                                 f"{type(data[key]).__name__}")
                timing[key] = tuple(data[key])
        rev = data.get("reverse", [])
        if not isinstance(rev, list):
            raise PlanDocumentError("reverse", f"must be a list of waypoint indexes, not {type(rev).__name__}")
        return VehiclePlan(id=vid, waypoints=np.asarray(wps, dtype=float), surveillance=tuple(surv),
                           reverse=tuple(rev), **timing)


def _timing(values: object, name: str, n: int) -> tuple[float, ...] | None:
    """``times_s`` or ``holds_s`` checked: one finite number >= 0 per waypoint; arrival times from 0,
    never decreasing."""
    if values is None:
        return None
    values = tuple(values)
    if len(values) != n:
        raise PlanDocumentError(name, f"has {len(values)} entries for {n} waypoints")
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape != (n,) or not (np.isfinite(arr).all() and (arr >= 0).all()) \
            or any(isinstance(v, bool) for v in values):
        for i, value in enumerate(values):  # name the first bad one
            number(value, f"{name}[{i}]", minimum=0.0)
    out = tuple(arr.tolist())
    if name == "times_s":
        if out[0] != 0.0:
            raise PlanDocumentError("times_s[0]", f"{out[0]!r}: the start is reached at 0 s")
        bad = np.flatnonzero(np.diff(arr) < 0) + 1
        if len(bad):
            raise PlanDocumentError(f"times_s[{bad[0]}]", f"{out[bad[0]]!r} s is before the previous waypoint's "
                                                          f"{out[bad[0] - 1]!r} s")
    return out
