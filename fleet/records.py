"""Typed records that travel over Zenoh, with their JSON form.

Units are in the field names; timestamps are integer nanoseconds of the
sender's wall clock (``time.time_ns()``). Dicts appear only at the JSON edge:
``to_json()`` gives bytes, ``from_json(bytes)`` validates and rebuilds.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import MISSING, asdict, dataclass, field, fields
from functools import cached_property
from typing import Any

from fleet.errors import RecordError
from mission_io.paramchange import ParamChange
from mtusp.document import Plan, VehiclePlan
from mtusp.vehicle import VehicleModel


def json_object(payload: bytes | str | dict, name: str) -> dict:
    """``payload`` (bytes, text or an already decoded dict) as a JSON object, else a RecordError
    naming ``name`` (the record's name in errors)."""
    if isinstance(payload, dict):
        return payload
    try:
        data = json.loads(payload)
    except (TypeError, ValueError) as exc:
        raise RecordError(f"{name} payload is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise RecordError(f"{name} payload must be a JSON object, got {type(data).__name__}")
    return data


def _decode(cls, payload: bytes | str | dict, name: str = "") -> dict:
    """The fields of ``cls`` in a JSON object (``name``: the record's name in errors, ``cls``'s by default)."""
    name = name or cls.__name__
    required = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
    return _decode_keys(json_object(payload, name), [f.name for f in fields(cls)], required, name)


def _decode_keys(data: dict, names, required, name: str) -> dict:
    """The keys ``names`` of ``data``; a RecordError naming ``name`` when one of ``required`` is absent."""
    missing = [key for key in required if key not in data]
    if missing:
        raise RecordError(f"{name} payload lacks {', '.join(missing)}")
    return {k: v for k, v in data.items() if k in names}


@dataclass(frozen=True)
class VehicleStatus:
    """What a bridge knows about its rover, published at >= 2 Hz.

    ``x_m``/``y_m`` are in the map frame (None until the first position);
    ``waypoint_reached`` is the highest index into the waypoints of mission
    ``plan_version`` the rover has reached (-1: none yet). ``mission_items``: how
    many items of that mission the rover holds as far as the bridge knows (fewer than
    the whole while the rest goes up behind a first window, :mod:`fleet.window`).

    The autopilot's own health, apart from the bridge's: ``heartbeat_age_s`` is how long
    before ``time_ns`` its last HEARTBEAT came (None: never), ``heartbeat_fresh`` whether that
    is within the bridge's timeout; ``gps_fix_type`` is MAVLink's GPS_FIX_TYPE (0 no GPS,
    1 no fix, 3 3D, 6 RTK fixed; :mod:`fleet.telemetry`), ``gps_satellites`` the satellites
    visible, ``gps_h_acc_m`` the receiver's horizontal accuracy, ``ekf_flags`` the
    EKF_STATUS_REPORT flags (ArduPilot only). None: not reported (yet). ``held``: the
    coordinator holds it for another rover (live separation), a wait that is not a stall.
    """

    vehicle: str
    sysid: int
    time_ns: int
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    altitude_m: float | None = None
    x_m: float | None = None
    y_m: float | None = None
    heading_deg: float | None = None
    ground_speed_m_s: float | None = None
    mode: str = ""
    armed: bool = False
    battery_remaining_pct: float | None = None
    battery_voltage_v: float | None = None
    mission_seq_current: int = -1
    mission_item_reached: int = -1
    waypoint_reached: int = -1
    mission_finished: bool = False
    mission_items: int = 0
    plan_version: int = 0
    last_heartbeat_ns: int = 0
    heartbeat_fresh: bool = False
    heartbeat_age_s: float | None = None
    position_age_s: float | None = None
    """How long before ``time_ns`` the autopilot's last position came (None: none yet, or not told)."""
    gps_fix_type: int | None = None
    gps_satellites: int | None = None
    gps_h_acc_m: float | None = None
    ekf_flags: int | None = None
    held: bool = False
    """Held by the coordinator (a :class:`fleet.commands.HoldCommand`) and not let go since."""
    fault: str = ""
    """The autopilot's last collision or crash report (a STATUSTEXT of severity CRITICAL or worse
    starting with "Collision" or "Crash"), until the rover is armed again; "" for none."""
    heard_sysids: tuple[int, ...] = ()
    """Other systems whose autopilot heartbeat the bridge hears on its link (a wrong ``sysid``)."""
    assigning: int = 0
    """The plan version whose mission the bridge is handing over to the rover now (settings, upload,
    verification, start; 0: none): an assignment still under way on a slow link, not a lost one, and
    a rover standing still for it, not a stalled one."""
    awaiting_mission: bool = False
    """The rover has reached the end of the first items of its mission while the bridge is still
    uploading the rest (:mod:`fleet.window`; a slow link): a wait of the bridge's, not a stall. It
    drives on once the rest is in."""

    @property
    def has_position(self) -> bool:
        return self.x_m is not None and self.y_m is not None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> bytes:
        return json.dumps(self.to_dict(), separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "VehicleStatus":
        data = _decode(cls, payload)
        try:
            if "heard_sysids" in data:
                data["heard_sysids"] = tuple(int(s) for s in data["heard_sysids"])
            return cls(**data)
        except (TypeError, ValueError) as exc:
            raise RecordError(f"VehicleStatus payload: {exc}") from None


@dataclass(frozen=True)
class Assignment:
    """A mission the coordinator gives one vehicle: its part of plan ``plan_version``, a view of the
    typed plan document ``document`` (the coordinator's plan itself, not a copy: its route, timing and
    vehicle model are read from it). Turned into a dict only at the Zenoh boundary (:meth:`to_json`,
    the vehicle's part alone; :meth:`from_json` rebuilds a one-vehicle document).

    ``waypoints_xy`` are map-frame metres; the first is where the vehicle stood when the plan was made.
    ``start`` asks the bridge to arm, switch to AUTO and start the mission once the upload is verified.
    ``sensor_range_m`` None is an unlimited range (the plan JSON's null). ``times_s`` and ``holds_s`` are
    the plan's timing of this route (None: untimed, no holds); the holds become the mission's waypoint
    hold times. ``reverse``: the waypoints a car reaches driving backwards (the plan's
    ``vehicles[i].reverse``; the mission's DO_SET_REVERSE). ``vehicle_model``: the plan's
    :class:`mtusp.vehicle.VehicleModel`.
    """

    vehicle: str
    plan_version: int
    document: Plan
    start: bool = True
    reason: str = "initial"
    keep_out: tuple = ()
    """The run's keep-out zones (the plan's ``keep_out`` list, map metres): the bridge puts them on the
    autopilot as its fence, with the rover's first start as its rally point (:mod:`mission_io.fence`)."""
    fence: str = "off"
    """FENCE_ACTION for them: ``hold``, ``rtl``, ``report``; ``off``: the fence is left alone."""
    held: bool = False
    """With ``start`` False: live separation holds the rover before its start (another is in its way);
    the bridge says ``held`` until a resume starts the mission (:class:`fleet.commands.HoldCommand`)."""
    carries_model: bool = True
    """The plan's vehicle model is the one the mission is for; False: none was given (an older
    coordinator's JSON without ``vehicle_model``, or :meth:`of_route` without one): its document has
    the default model, and the bridge drives by its own ``--vehicle-model``."""

    def __post_init__(self) -> None:
        if not isinstance(self.document, Plan):
            raise RecordError(f"assignment for {self.vehicle!r}: its plan is a {type(self.document).__name__}")
        try:
            self.document.vehicle_plan(self.vehicle)
        except LookupError as exc:
            raise RecordError(f"assignment for {self.vehicle!r}: {exc}") from None
        object.__setattr__(self, "keep_out", tuple(self.keep_out))

    @classmethod
    def of_route(cls, vehicle: str, plan_version: int, waypoints_xy, *, surveillance=(),
                 sensor_range_m: float | None = None, alpha: float = 1.0, times_s=None, holds_s=None, reverse=(),
                 vehicle_model: VehicleModel | None = None, **run) -> "Assignment":
        """The assignment of one route as a one-vehicle plan (``run``: ``start``, ``reason``, ``keep_out``,
        ``fence``, ``held``); RecordError naming what is wrong."""
        pts = tuple((float(x), float(y)) for x, y in waypoints_xy)
        if not pts:
            raise RecordError(f"assignment for {vehicle!r} has no waypoints")
        for name, value in (("times_s", times_s), ("holds_s", holds_s)):
            if value is not None and len(value) != len(pts):
                raise RecordError(f"assignment for {vehicle!r}: {len(value)} {name} for {len(pts)} waypoints")
        try:
            route = VehiclePlan(id=vehicle, waypoints=pts, surveillance=tuple(int(i) for i in surveillance),
                                times_s=None if times_s is None else tuple(float(t) for t in times_s),
                                holds_s=None if holds_s is None else tuple(float(t) for t in holds_s),
                                reverse=tuple(int(i) for i in reverse))
            document = Plan(vehicles=(route,), sensor_range_m=math.inf if sensor_range_m is None else sensor_range_m,
                            alpha=alpha, vehicle=vehicle_model if vehicle_model is not None else VehicleModel())
        except (TypeError, ValueError) as exc:
            raise RecordError(f"assignment for {vehicle!r}: {exc}") from None
        return cls(vehicle=vehicle, plan_version=plan_version, document=document,
                   carries_model=vehicle_model is not None, **run)

    @cached_property
    def route(self) -> VehiclePlan:
        """This vehicle's path in the plan."""
        return self.document.vehicle_plan(self.vehicle)

    @cached_property
    def waypoints_xy(self) -> tuple[tuple[float, float], ...]:
        return tuple((float(x), float(y)) for x, y in self.route.waypoints)

    @property
    def surveillance(self) -> tuple[int, ...]:
        return self.route.surveillance

    @property
    def times_s(self) -> tuple[float, ...] | None:
        return self.route.times_s

    @property
    def holds_s(self) -> tuple[float, ...] | None:
        return self.route.holds_s

    @property
    def reverse(self) -> tuple[int, ...]:
        return self.route.reverse

    @property
    def sensor_range_m(self) -> float | None:
        """The plan's sensor range; None: unlimited."""
        rng = self.document.sensor_range_m
        return None if math.isinf(rng) else rng

    @property
    def alpha(self) -> float:
        return self.document.alpha

    @property
    def vehicle_model(self) -> VehicleModel:
        return self.document.vehicle

    def plan(self) -> Plan:
        """This vehicle's part as a one-vehicle plan document (docs/plan-format.md), its vehicle model included."""
        doc = self.document
        if len(doc.vehicles) == 1:
            return doc
        return Plan(vehicles=(self.route,), sensor_range_m=doc.sensor_range_m, alpha=doc.alpha, vehicle=doc.vehicle)

    def to_json(self) -> bytes:
        """The vehicle's part alone: the keys of :data:`_ASSIGNMENT_JSON`, in its order."""
        d = {key: value for key, write in _ASSIGNMENT_JSON.items() if (value := write(self)) is not _OMITTED}
        return json.dumps(d, separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "Assignment":
        data = _decode_keys(json_object(payload, "Assignment"), _ASSIGNMENT_JSON, _ASSIGNMENT_REQUIRED, "Assignment")
        try:
            from mission_io.fence import FenceAction

            FenceAction(data.get("fence", "off"))   # an unknown action is refused before any upload
            model = data.pop("vehicle_model", None)
            return cls.of_route(data.pop("vehicle"), data.pop("plan_version"), data.pop("waypoints_xy"),
                                vehicle_model=None if model is None else VehicleModel.from_json(model), **data)
        except (TypeError, ValueError) as exc:
            raise RecordError(f"Assignment payload: {exc}") from None


def _listed(values) -> list | None:
    return None if values is None else list(values)


_OMITTED = object()
"""What a writer of :data:`_ASSIGNMENT_JSON` returns for a key left out of the JSON."""

_ASSIGNMENT_JSON = {
    "vehicle": lambda a: a.vehicle,
    "plan_version": lambda a: a.plan_version,
    "waypoints_xy": lambda a: [list(p) for p in a.waypoints_xy],
    "surveillance": lambda a: list(a.surveillance),
    "start": lambda a: a.start,
    "reason": lambda a: a.reason,
    "sensor_range_m": lambda a: a.sensor_range_m,
    "alpha": lambda a: a.alpha,
    "times_s": lambda a: _listed(a.times_s),
    "holds_s": lambda a: _listed(a.holds_s),
    # only when there is one, as before reversing and fences: older bridges read the payload
    "reverse": lambda a: list(a.reverse) if a.reverse else _OMITTED,
    "keep_out": lambda a: list(a.keep_out) if a.keep_out else _OMITTED,
    "fence": lambda a: a.fence if a.keep_out else _OMITTED,
    "held": lambda a: a.held,
    "vehicle_model": lambda a: a.vehicle_model.to_json() if a.carries_model else _OMITTED,   # the plan's ``vehicle``
}
"""The keys of an assignment's JSON (those of ``fleet/records.py`` since the first bridges, and
``vehicle_model``), in their order, each with how it is written from an :class:`Assignment`; read
back, each but :data:`_ASSIGNMENT_REQUIRED` takes :meth:`Assignment.of_route`'s default when absent."""

_ASSIGNMENT_REQUIRED = ("vehicle", "plan_version", "waypoints_xy")


@dataclass(frozen=True)
class AssignmentReply:
    """The bridge's answer to an assignment: uploaded (and verified) or why not."""

    vehicle: str
    plan_version: int
    ok: bool
    items: int = 0
    started: bool = False
    error: str = ""
    upload_ns: int = 0
    first_items: int = 0
    """How many of the ``items`` the rover held when it started: all of them, or a first window
    (the rest is uploaded while it drives, :mod:`fleet.window`). 0: not said (an older bridge)."""
    time_ns: int = field(default_factory=time.time_ns)
    params_changed: tuple[ParamChange, ...] = ()
    """The navigation parameters the bridge set on the rover since its last reply (``[name, old, new]`` each
    in the JSON)."""

    def to_json(self) -> bytes:
        d = {**asdict(self), "params_changed": [c.to_list() for c in self.params_changed]}
        return json.dumps(d, separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "AssignmentReply":
        data = _decode(cls, payload)
        try:
            changes = tuple(ParamChange.of(c) for c in data.pop("params_changed", ()))
            return cls(**data, params_changed=changes)
        except (TypeError, ValueError) as exc:
            raise RecordError(f"AssignmentReply payload: {exc}") from None
