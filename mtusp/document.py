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

The vehicle-id rule is part of the document too: the Zenoh keys (:mod:`fleet.keys`) and log
topics (:mod:`mission_io.mcaplog.topics`) that carry an id call :func:`check_vehicle_id` of this
module, naming their own error type where they need one (``check_vehicle_id(vehicle, LogError)``).

Its parts, each a module of the document layer: :mod:`mtusp.planfields` (the field checks, the
error, the vehicle-id rule), :mod:`mtusp.vehicleplan` (:class:`VehiclePlan`) and
:mod:`mtusp.planstats` (:class:`Objective`, :class:`PlanStats`, :class:`Verification`); every
name stays importable from here.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any, Mapping

from mtusp.planfields import (VEHICLE_ID_PATTERN, PlanDocumentError, VehicleIdError, at, check_vehicle_id,
                              frozen_extra, is_number, is_vehicle_id, json_object, number, refuse_unknown, require)
from mtusp.planstats import Objective, PlanStats, Verification
from mtusp.vehicle import VehicleModel
from mtusp.vehicleplan import VehiclePlan
from mtusp.zones import KeepOut, KeepOutError

__all__ = [
    "FORMAT_VERSION", "VEHICLE_ID_PATTERN", "Objective", "Plan", "PlanDocumentError", "PlanStats", "VehicleIdError",
    "VehiclePlan", "Verification", "check_vehicle_id", "is_vehicle_id", "plan_schema",
]

FORMAT_VERSION = 1
"""The plan format this module reads and writes; a file may say so in an optional ``"format"`` key."""

_OBJECTIVE_ABS_TOL_M = 1e-3


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return resources.files("mtusp").joinpath("schemas/plan.schema.json").read_text(encoding="utf-8")


def plan_schema() -> dict[str, Any]:
    """The JSON Schema (draft 7) of the plan file, as shipped in ``mtusp/schemas/plan.schema.json``."""
    return json.loads(_schema_text())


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
        if not (is_number(self.alpha) and 0.0 <= self.alpha <= 1.0):
            raise PlanDocumentError("alpha", f"{self.alpha!r} must be a number in [0, 1]")
        object.__setattr__(self, "alpha", float(self.alpha))
        if self.separation_m is not None:
            object.__setattr__(self, "separation_m", number(self.separation_m, "separation_m", minimum=0.0))
        if not isinstance(self.keep_out, KeepOut):
            raise PlanDocumentError("keep_out", f"is a {type(self.keep_out).__name__}, not a KeepOut")
        if not isinstance(self.vehicle, VehicleModel):
            raise PlanDocumentError("vehicle", f"is a {type(self.vehicle).__name__}, not a VehicleModel")
        clash = sorted(set(self.extra) & set(_PLAN_KEYS))
        if clash:
            raise PlanDocumentError(clash[0], "is a known key, not an extra")
        object.__setattr__(self, "extra", frozen_extra(self.extra))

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
        data = json_object(data, "")
        if "format" in data and data["format"] != FORMAT_VERSION:
            raise PlanDocumentError("format", f"{data['format']!r}: this reader knows plan format {FORMAT_VERSION}")
        require(data, ("vehicles", "sensor_range", "alpha"), "")
        vehicles_json = data["vehicles"]
        if not isinstance(vehicles_json, list) or not vehicles_json:
            raise PlanDocumentError("vehicles", "must be a non-empty list")
        vehicles = []
        for k, v in enumerate(vehicles_json):
            with at(f"vehicles[{k}]"):
                vehicles.append(VehiclePlan.from_json(v))
        rng = data["sensor_range"]
        sensor_range_m = math.inf if rng is None else number(rng, "sensor_range", positive=True)
        alpha = number(data["alpha"], "alpha")
        stats = verification = None
        if "stats" in data:
            with at("stats"):
                stats = PlanStats.from_json(data["stats"])
        if "verification" in data:
            with at("verification"):
                verification = Verification.from_json(data["verification"])
        with at("vehicle"):
            vehicle = VehicleModel.from_json(data.get("vehicle"))
        extra = {k: v for k, v in data.items() if k not in _PLAN_KEYS and k != "format"}
        separation_m = None if data.get("separation_m") is None else \
            number(data["separation_m"], "separation_m", minimum=0.0)
        try:
            keep_out = KeepOut.from_json(data.get("keep_out", []))
        except KeepOutError as exc:
            raise PlanDocumentError("keep_out", str(exc)) from None
        with at(""):
            plan = Plan(vehicles=tuple(vehicles), sensor_range_m=sensor_range_m, alpha=alpha, stats=stats,
                        verification=verification, vehicle=vehicle, separation_m=separation_m,
                        keep_out=keep_out, extra=extra)
        if "objective" in data:
            _check_objective(data["objective"], plan)
        return plan


def _check_objective(data: object, plan: Plan) -> None:
    data = json_object(data, "objective")
    refuse_unknown(data, ("makespan", "total", "makespan_s"), "objective")
    tol = _OBJECTIVE_ABS_TOL_M + 1e-9 * sum(len(v.waypoints) for v in plan.vehicles)
    checks = [("makespan", plan.makespan_m), ("total", plan.total_m)]
    if plan.makespan_s is not None:
        checks.append(("makespan_s", plan.makespan_s))
    for key, value in checks:
        if key in data:
            written = number(data[key], f"objective.{key}", minimum=0.0)
            if abs(written - value) > tol + 1e-9 * value:
                unit, source = ("s", "times") if key == "makespan_s" else ("m", "waypoints")
                raise PlanDocumentError(f"objective.{key}", f"{written:g} {unit} disagrees with the {source} "
                                                            f"({value:.6f} {unit})")
