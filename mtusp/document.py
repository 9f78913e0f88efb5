"""The plan document: what the planner writes and every later stage reads.

One typed record, :class:`Plan` (with :class:`VehiclePlan`, :class:`Objective`,
:class:`PlanStats`, :class:`Verification` and the vehicle block
:class:`mtusp.vehicle.VehicleModel`), its JSON form (``to_json`` / ``from_json``) and its
JSON Schema (``mtusp/schemas/plan.schema.json``, :func:`plan_schema`). The file format,
field by field, is described in ``docs/plan-format.md``. Dicts appear only at the JSON
edge; Python names carry units (``sensor_range_m``), the JSON keys are the format's own.

Reading a bad document raises one :class:`PlanDocumentError` whose ``path`` names the
bad field (``vehicles[1].waypoints[3]``). Unknown top-level keys, unknown keys of
``stats`` and of ``verification`` are kept and written back (an outside tool may annotate
a plan); unknown keys of a vehicle entry, of ``objective`` and of the ``vehicle`` block
are refused (a misspelt ``surveillance`` or ``speed_m_s`` must not be dropped silently).

The vehicle-id rule lives here too: a vehicle id is part of the plan, and the Zenoh keys
(:mod:`fleet.keys`) and log topics (:mod:`mission_io.mcaplog.topics`) that carry it call
:func:`check_vehicle_id` of this module, naming their own error type where they need one
(``check_vehicle_id(vehicle, LogError)``).
"""

from __future__ import annotations

import copy
import json
import math
import re
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Any, Iterator, Mapping

import numpy as np

from mtusp.errors import PlanInputError
from mtusp.vehicle import VehicleModel
from mtusp.zones import KeepOut, KeepOutError

__all__ = [
    "FORMAT_VERSION", "VEHICLE_ID_PATTERN", "Objective", "Plan", "PlanDocumentError", "PlanStats", "VehicleIdError",
    "VehiclePlan", "Verification", "check_vehicle_id", "is_vehicle_id", "plan_schema",
]

FORMAT_VERSION = 1
"""The plan format this module reads and writes; a file may say so in an optional ``"format"`` key."""

VEHICLE_ID_PATTERN = r"^[A-Za-z0-9_\-]+$"
"""A vehicle id: letters, digits, ``_`` or ``-`` (one chunk of a Zenoh key and of a log topic)."""

_VEHICLE_ID = re.compile(VEHICLE_ID_PATTERN)
_VEHICLE_ID_RULE = "letters, digits, '_' or '-'"  # the pattern in words, for every message about a bad id
_OBJECTIVE_ABS_TOL_M = 1e-3
_EMPTY: Mapping[str, Any] = MappingProxyType({})


class VehicleIdError(PlanInputError):
    """A vehicle id that breaks :data:`VEHICLE_ID_PATTERN`."""


class PlanDocumentError(PlanInputError):
    """A plan document or plan JSON that breaks the format; ``path`` names the bad field."""

    def __init__(self, path: str, problem: str) -> None:
        self.path = path
        self.problem = problem
        where = f"plan JSON field {path}" if path else "plan JSON"
        super().__init__(f"{where}: {problem} (format: docs/plan-format.md)")


def is_vehicle_id(vehicle: object) -> bool:
    """True if ``vehicle`` is a string that matches :data:`VEHICLE_ID_PATTERN`."""
    return isinstance(vehicle, str) and _VEHICLE_ID.fullmatch(vehicle) is not None


def check_vehicle_id(vehicle: str, error: type[Exception] = VehicleIdError) -> str:
    """Return ``vehicle`` if it is a valid vehicle id, else raise ``error`` (by default
    :class:`VehicleIdError`, a ValueError) with one line naming the id and the rule. A caller whose
    errors are its own passes its type (``mission_io.mcaplog.topics``: ``LogError``)."""
    if not is_vehicle_id(vehicle):
        raise error(f"vehicle id {vehicle!r} must be {_VEHICLE_ID_RULE}")
    return vehicle


def _check_plan_vehicle_id(vehicle: object) -> None:
    """The vehicle-id rule as a plan document states it: :class:`PlanDocumentError` at field ``id``."""
    if not is_vehicle_id(vehicle):
        raise PlanDocumentError("id", f"{vehicle!r} must be {_VEHICLE_ID_RULE}")


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return resources.files("mtusp").joinpath("schemas/plan.schema.json").read_text(encoding="utf-8")


def plan_schema() -> dict[str, Any]:
    """The JSON Schema (draft 7) of the plan file, as shipped in ``mtusp/schemas/plan.schema.json``."""
    return json.loads(_schema_text())


# -- helpers: paths, JSON types --------------------------------------------------------------------

def _join(prefix: str, path: str) -> str:
    if not prefix:
        return path
    if not path:
        return prefix
    return f"{prefix}{path}" if path.startswith("[") else f"{prefix}.{path}"


@contextmanager
def _at(prefix: str) -> Iterator[None]:
    """Errors raised inside name their field below ``prefix``."""
    try:
        yield
    except PlanDocumentError as exc:
        raise PlanDocumentError(_join(prefix, exc.path), exc.problem) from None
    except PlanInputError as exc:  # e.g. VehicleModel's own checks
        raise PlanDocumentError(prefix, str(exc)) from None


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _object(data: object, path: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise PlanDocumentError(path, f"must be an object, not {type(data).__name__}")
    return data


def _require(data: Mapping[str, Any], keys: tuple[str, ...], path: str) -> None:
    for key in keys:
        if key not in data:
            raise PlanDocumentError(_join(path, key), "is missing")


def _refuse_unknown(data: Mapping[str, Any], known: tuple[str, ...], path: str) -> None:
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise PlanDocumentError(_join(path, str(unknown[0])), f"unknown key (known: {', '.join(known)})")


def _number(value: object, path: str, *, minimum: float | None = None, positive: bool = False) -> float:
    if not _is_number(value):
        raise PlanDocumentError(path, f"{value!r} is not a finite number")
    if positive and not value > 0:
        raise PlanDocumentError(path, f"{value!r} must be > 0")
    if minimum is not None and value < minimum:
        raise PlanDocumentError(path, f"{value!r} must be >= {minimum:g}")
    return float(value)


def _integer(value: object, path: str, *, minimum: int | None = None) -> int:
    if not _is_int(value):
        raise PlanDocumentError(path, f"{value!r} is not an integer")
    if minimum is not None and value < minimum:
        raise PlanDocumentError(path, f"{value!r} must be >= {minimum}")
    return int(value)


def _string(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise PlanDocumentError(path, f"{value!r} is not a string")
    return value


def _frozen_extra(extra: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(copy.deepcopy(dict(extra))) if extra else _EMPTY


# -- the records ----------------------------------------------------------------------------------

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
        _check_plan_vehicle_id(self.id)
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
            if not _is_int(i) or not 0 <= i < len(wps):
                raise PlanDocumentError(f"surveillance[{k}]", f"{i!r} is not a waypoint index 0..{len(wps) - 1}")
        object.__setattr__(self, "surveillance", tuple(int(i) for i in surv))
        rev = tuple(self.reverse)
        for k, i in enumerate(rev):
            if not _is_int(i) or not 1 <= i < len(wps) or (k and i <= rev[k - 1]):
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
        data = _object(data, "")
        _require(data, ("id", "waypoints"), "")
        _refuse_unknown(data, ("id", "waypoints", "surveillance", "times_s", "holds_s", "reverse"), "")
        vid = data["id"]
        _check_plan_vehicle_id(vid)
        wps = data["waypoints"]
        if not isinstance(wps, list) or not wps:
            raise PlanDocumentError("waypoints", "must be a non-empty list of [x, y] in metres")
        for i, p in enumerate(wps):
            if not (isinstance(p, list) and len(p) == 2 and all(_is_number(c) for c in p)):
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
            _number(value, f"{name}[{i}]", minimum=0.0)
    out = tuple(arr.tolist())
    if name == "times_s":
        if out[0] != 0.0:
            raise PlanDocumentError("times_s[0]", f"{out[0]!r}: the start is reached at 0 s")
        bad = np.flatnonzero(np.diff(arr) < 0) + 1
        if len(bad):
            raise PlanDocumentError(f"times_s[{bad[0]}]", f"{out[bad[0]]!r} s is before the previous waypoint's "
                                                          f"{out[bad[0] - 1]!r} s")
    return out


@dataclass(frozen=True, kw_only=True)
class Objective:
    """What the paths achieve: the longest path and the sum of all paths, in metres."""

    makespan_m: float
    total_m: float
    makespan_s: float | None = None
    """The latest finishing time of a timed plan, holds included (None: untimed)."""

    def to_json(self) -> dict[str, float]:
        out = {"makespan": round(self.makespan_m, 6), "total": round(self.total_m, 6)}
        if self.makespan_s is not None:
            out["makespan_s"] = round(self.makespan_s, 6)
        return out


_STATS_KEYS = {  # JSON key -> Python field
    "sets": "sets", "seconds": "elapsed_s", "iterations": "iterations", "seed": "seed", "method": "method",
    "cover": "cover", "candidates": "candidates", "evaluations": "evaluations", "improvements": "improvements",
    "seconds_setup": "setup_s", "target_cells": "target_cells", "unreachable_cells": "unreachable_cells",
    "grid": "grid", "resolution": "resolution_m",
}


@dataclass(frozen=True, kw_only=True)
class PlanStats:
    """How the plan was made: ``sets`` in the cover, ``elapsed_s`` of planning (``setup_s`` of it
    before the search), search ``iterations`` with ``seed``, and the grid planned on.

    The first four are the format's required keys; the others are None when a file does not
    hold them (and are then not written)."""

    sets: int
    elapsed_s: float
    iterations: int
    seed: int
    method: str | None = None
    cover: str | None = None
    candidates: int | None = None
    evaluations: int | None = None
    improvements: int | None = None
    setup_s: float | None = None
    target_cells: int | None = None
    unreachable_cells: int | None = None
    grid: tuple[int, int] | None = None
    resolution_m: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Keys of the JSON ``stats`` block this module does not know (``version`` in a fleet run), kept."""

    def __post_init__(self) -> None:
        if self.grid is not None:
            object.__setattr__(self, "grid", tuple(int(n) for n in self.grid))
        clash = sorted(set(self.extra) & set(_STATS_KEYS))
        if clash:
            raise PlanDocumentError(clash[0], "is a known stats key, not an extra")
        object.__setattr__(self, "extra", _frozen_extra(self.extra))

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, name in _STATS_KEYS.items():
            value = getattr(self, name)
            if value is not None:
                out[key] = list(value) if name == "grid" else value
        out.update(copy.deepcopy(dict(self.extra)))
        return out

    @staticmethod
    def from_json(data: object) -> "PlanStats":
        data = _object(data, "")
        _require(data, ("sets", "seconds", "iterations", "seed"), "")
        kw: dict[str, Any] = {}
        for key in ("sets", "iterations", "candidates", "evaluations", "improvements", "target_cells",
                    "unreachable_cells"):
            if key in data:
                kw[_STATS_KEYS[key]] = _integer(data[key], key, minimum=0)
        if "seed" in data:
            kw["seed"] = _integer(data["seed"], "seed")
        for key in ("seconds", "seconds_setup"):
            if key in data:
                kw[_STATS_KEYS[key]] = _number(data[key], key, minimum=0.0)
        if "resolution" in data:
            kw["resolution_m"] = _number(data["resolution"], "resolution", positive=True)
        for key in ("method", "cover"):
            if key in data:
                kw[key] = _string(data[key], key)
        if "grid" in data:
            grid = data["grid"]
            if not (isinstance(grid, list) and len(grid) == 2 and all(_is_int(n) and n >= 0 for n in grid)):
                raise PlanDocumentError("grid", f"{grid!r} is not [rows, columns]")
            kw["grid"] = tuple(grid)
        kw["extra"] = {k: v for k, v in data.items() if k not in _STATS_KEYS}
        return PlanStats(**kw)


_VERIFICATION_KEYS = ("ok", "coverage", "target_cells", "covered_cells", "unreachable_cells",
                      "blocked_segments", "points_outside")


@dataclass(frozen=True, kw_only=True)
class Verification:
    """The plan's own check, as written: ``ok``, the ``coverage`` share (0..1) of the reachable free
    cells seen, and the (vehicle id, index) of any segment crossing an obstacle or waypoint outside
    free space."""

    ok: bool
    coverage: float
    target_cells: int
    covered_cells: int
    unreachable_cells: int = 0
    blocked_segments: tuple[tuple[str, int], ...] = ()
    points_outside: tuple[tuple[str, int], ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Keys of the JSON ``verification`` block this module does not know, kept."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "blocked_segments", tuple((str(v), int(k)) for v, k in self.blocked_segments))
        object.__setattr__(self, "points_outside", tuple((str(v), int(k)) for v, k in self.points_outside))
        object.__setattr__(self, "extra", _frozen_extra(self.extra))

    @staticmethod
    def from_report(report: Any) -> "Verification":
        """From :class:`mtusp.visibility.VerificationReport` (through its JSON, so new fields are kept)."""
        return Verification.from_json(report.to_json())

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"ok": self.ok, "coverage": self.coverage, "target_cells": self.target_cells,
                               "covered_cells": self.covered_cells, "unreachable_cells": self.unreachable_cells,
                               "blocked_segments": [list(s) for s in self.blocked_segments],
                               "points_outside": [list(s) for s in self.points_outside]}
        out.update(copy.deepcopy(dict(self.extra)))
        return out

    @staticmethod
    def from_json(data: object) -> "Verification":
        data = _object(data, "")
        _require(data, ("ok", "coverage", "target_cells", "covered_cells"), "")
        if not isinstance(data["ok"], bool):
            raise PlanDocumentError("ok", f"{data['ok']!r} is not true or false")
        coverage = _number(data["coverage"], "coverage", minimum=0.0)
        if coverage > 1.0:
            raise PlanDocumentError("coverage", f"{coverage!r} must be a share in [0, 1]")
        kw: dict[str, Any] = {"ok": data["ok"], "coverage": coverage}
        for key in ("target_cells", "covered_cells", "unreachable_cells"):
            if key in data:
                kw[key] = _integer(data[key], key, minimum=0)
        for key in ("blocked_segments", "points_outside"):
            items = data.get(key, [])
            if not isinstance(items, list):
                raise PlanDocumentError(key, "must be a list of [vehicle id, index]")
            for i, item in enumerate(items):
                if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str) and _is_int(item[1])):
                    raise PlanDocumentError(f"{key}[{i}]", f"{item!r} is not [vehicle id, index]")
            kw[key] = tuple(tuple(item) for item in items)
        kw["extra"] = {k: v for k, v in data.items() if k not in _VERIFICATION_KEYS}
        return Verification(**kw)


_PLAN_KEYS = ("vehicles", "sensor_range", "alpha", "objective", "stats", "verification", "vehicle", "separation_m",
              "keep_out")


@dataclass(frozen=True, kw_only=True)
class Plan:
    """The plan document: one path per vehicle, the sensor range and objective weight they were
    planned for, how they were made (``stats``), their check (``verification``) and the vehicle
    model they were made for (``vehicle``; what the upload applies to the autopilot).

    ``sensor_range_m`` is ``math.inf`` for an unlimited range (``null`` in JSON); ``alpha`` in
    [0, 1] weighs the makespan against the total length; ``separation_m`` is the gap between the
    vehicles' bodies (discs of ``vehicle.robot_radius_m``) the timed routes keep (None: not planned for).
    """

    vehicles: tuple[VehiclePlan, ...]
    sensor_range_m: float
    alpha: float
    stats: PlanStats | None = None
    verification: Verification | None = None
    vehicle: VehicleModel = field(default_factory=VehicleModel)
    separation_m: float | None = None
    keep_out: KeepOut = field(default_factory=KeepOut)
    """The keep-out zones and inclusion boundary it was planned around (:mod:`mtusp.zones`)."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Top-level JSON keys this module does not know, kept and written back."""

    def __post_init__(self) -> None:
        vehicles = tuple(self.vehicles)
        if not vehicles:
            raise PlanDocumentError("vehicles", "must hold at least one vehicle")
        seen: set[str] = set()
        for k, v in enumerate(vehicles):
            if not isinstance(v, VehiclePlan):
                raise PlanDocumentError(f"vehicles[{k}]", f"is a {type(v).__name__}, not a VehiclePlan")
            if v.id in seen:
                raise PlanDocumentError(f"vehicles[{k}].id", f"{v.id!r} appears twice")
            seen.add(v.id)
        object.__setattr__(self, "vehicles", vehicles)
        rng = self.sensor_range_m
        if not (isinstance(rng, (int, float)) and not isinstance(rng, bool) and rng > 0):
            raise PlanDocumentError("sensor_range", f"{rng!r} must be > 0 (null: unlimited)")
        object.__setattr__(self, "sensor_range_m", float(rng))
        if not (_is_number(self.alpha) and 0.0 <= self.alpha <= 1.0):
            raise PlanDocumentError("alpha", f"{self.alpha!r} must be a number in [0, 1]")
        object.__setattr__(self, "alpha", float(self.alpha))
        if self.separation_m is not None:
            object.__setattr__(self, "separation_m", _number(self.separation_m, "separation_m", minimum=0.0))
        if not isinstance(self.keep_out, KeepOut):
            raise PlanDocumentError("keep_out", f"is a {type(self.keep_out).__name__}, not a KeepOut")
        if not isinstance(self.vehicle, VehicleModel):
            raise PlanDocumentError("vehicle", f"is a {type(self.vehicle).__name__}, not a VehicleModel")
        clash = sorted(set(self.extra) & set(_PLAN_KEYS))
        if clash:
            raise PlanDocumentError(clash[0], "is a known key, not an extra")
        object.__setattr__(self, "extra", _frozen_extra(self.extra))

    @property
    def makespan_m(self) -> float:
        """Length of the longest path."""
        return max((v.length_m for v in self.vehicles), default=0.0)

    @property
    def total_m(self) -> float:
        """Sum of the path lengths."""
        return float(sum(v.length_m for v in self.vehicles))

    @property
    def makespan_s(self) -> float | None:
        """The latest finishing time, holds included; None unless every route is timed."""
        ends = [v.finish_s for v in self.vehicles]
        return None if any(e is None for e in ends) else max(ends)

    @property
    def objective(self) -> Objective:
        return Objective(makespan_m=self.makespan_m, total_m=self.total_m, makespan_s=self.makespan_s)

    @property
    def vehicle_ids(self) -> tuple[str, ...]:
        return tuple(v.id for v in self.vehicles)

    def vehicle_plan(self, vid: str) -> VehiclePlan:
        """The path of vehicle ``vid``; LookupError if the plan has none."""
        for v in self.vehicles:
            if v.id == vid:
                return v
        raise LookupError(f"no vehicle {vid!r} in the plan (vehicles: {', '.join(self.vehicle_ids)})")

    def to_json(self) -> dict[str, Any]:
        """The plan JSON (a dict ready for ``json.dumps``)."""
        out: dict[str, Any] = {
            "vehicles": [v.to_json() for v in self.vehicles],
            "sensor_range": None if math.isinf(self.sensor_range_m) else self.sensor_range_m,
            "alpha": self.alpha,
            "objective": self.objective.to_json(),
        }
        if self.stats is not None:
            out["stats"] = self.stats.to_json()
        if self.verification is not None:
            out["verification"] = self.verification.to_json()
        out["vehicle"] = self.vehicle.to_json()
        if self.separation_m is not None:
            out["separation_m"] = self.separation_m
        if self.keep_out:
            out["keep_out"] = self.keep_out.to_json()
        out.update(copy.deepcopy(dict(self.extra)))
        return out

    @staticmethod
    def from_json(data: object) -> "Plan":
        """Read a plan JSON (parsed); raises :class:`PlanDocumentError` naming the first bad field.

        A file without ``vehicle`` was made for the default :class:`VehicleModel` (skid steering).
        ``objective``, derived from the waypoints, is checked against them when present.
        """
        data = _object(data, "")
        if "format" in data and data["format"] != FORMAT_VERSION:
            raise PlanDocumentError("format", f"{data['format']!r}: this reader knows plan format {FORMAT_VERSION}")
        _require(data, ("vehicles", "sensor_range", "alpha"), "")
        vehicles_json = data["vehicles"]
        if not isinstance(vehicles_json, list) or not vehicles_json:
            raise PlanDocumentError("vehicles", "must be a non-empty list")
        vehicles = []
        for k, v in enumerate(vehicles_json):
            with _at(f"vehicles[{k}]"):
                vehicles.append(VehiclePlan.from_json(v))
        rng = data["sensor_range"]
        sensor_range_m = math.inf if rng is None else _number(rng, "sensor_range", positive=True)
        alpha = _number(data["alpha"], "alpha")
        stats = verification = None
        if "stats" in data:
            with _at("stats"):
                stats = PlanStats.from_json(data["stats"])
        if "verification" in data:
            with _at("verification"):
                verification = Verification.from_json(data["verification"])
        with _at("vehicle"):
            vehicle = VehicleModel.from_json(data.get("vehicle"))
        extra = {k: v for k, v in data.items() if k not in _PLAN_KEYS and k != "format"}
        separation_m = None if data.get("separation_m") is None else \
            _number(data["separation_m"], "separation_m", minimum=0.0)
        try:
            keep_out = KeepOut.from_json(data.get("keep_out", []))
        except KeepOutError as exc:
            raise PlanDocumentError("keep_out", str(exc)) from None
        with _at(""):
            plan = Plan(vehicles=tuple(vehicles), sensor_range_m=sensor_range_m, alpha=alpha, stats=stats,
                        verification=verification, vehicle=vehicle, separation_m=separation_m,
                        keep_out=keep_out, extra=extra)
        if "objective" in data:
            _check_objective(data["objective"], plan)
        return plan


def _check_objective(data: object, plan: Plan) -> None:
    data = _object(data, "objective")
    _refuse_unknown(data, ("makespan", "total", "makespan_s"), "objective")
    tol = _OBJECTIVE_ABS_TOL_M + 1e-9 * sum(len(v.waypoints) for v in plan.vehicles)
    checks = [("makespan", plan.makespan_m), ("total", plan.total_m)]
    if plan.makespan_s is not None:
        checks.append(("makespan_s", plan.makespan_s))
    for key, value in checks:
        if key in data:
            written = _number(data[key], f"objective.{key}", minimum=0.0)
            if abs(written - value) > tol + 1e-9 * value:
                unit, source = ("s", "times") if key == "makespan_s" else ("m", "waypoints")
                raise PlanDocumentError(f"objective.{key}", f"{written:g} {unit} disagrees with the {source} "
                                                            f"({value:.6f} {unit})")
