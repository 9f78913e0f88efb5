"""The autopilot settings a plan's vehicle block needs, and putting them on a vehicle.

A plan is made for a :class:`mtusp.vehicle.VehicleModel` (steering, clearance, turning
radius, speed). Whether the rover drives that plan depends on a few autopilot parameters
that decide how it tracks the path; :func:`required_settings` says which and what they
must be (pure), :func:`apply_nav_settings` reads them on one vehicle, refuses a plan the
vehicle cannot drive, sets what differs (PARAM_SET, read back) and reports what changed.

Which parameters, per flavour, is the autopilot's (:meth:`mission_io.autopilot.Autopilot.nav_settings`,
``detect_steering``, ``limit_params``; :mod:`mission_io.autopilot.ardupilot`, :mod:`mission_io.autopilot.px4`).
Every flavour gets the plan's speed and the waypoint radius :func:`waypoint_radius_m`: the rover takes
a waypoint as reached within this radius and turns for the next one, so at a corner it cuts across by
up to the radius. It is at most the plan's clearance (the margin the planner kept beyond the robot
radius) and at most half the shortest leg (a larger radius makes a waypoint count as reached before
the rover got near it, cutting two corners at once), never above 0.5 m nor below 0.25 m (closer than
that the EKF position and the stop accuracy of a rover at 1 m/s, 0.15-0.30 m on SITL, make a waypoint
hard to reach at all). Skid plans make sharp turns in place; car plans need the lateral acceleration
for their turning radius. Names a vehicle lacks are skipped and reported as missing.

A car plan on a skid rover is fine (it can drive any curve); a skid plan on a car rover is
refused with one line. Steering that cannot be told from the parameters is not refused
(logged as a warning).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Iterable, Sequence

from mission_io.autopilot import autopilot_for
from mission_io.autopilot.base import Detected, NavSetting
from mission_io.errors import MissionIOError
from mission_io.paramchange import ParamChange
from mission_io.flavour import flavour_or_default
from mtusp.variants import Steering

if TYPE_CHECKING:  # the vehicle model's type only; any object with these fields works
    from mtusp.vehicle import VehicleModel

    from mission_io.params import VehicleParams

__all__ = ["NavSetting", "ParamChange", "NavReport", "SteeringMismatchError", "SpeedLimitError", "required_settings",
           "max_speed_m_s",
           "waypoint_radius_m", "shortest_leg_m", "detect_steering", "check_steering", "apply_nav_settings",
           "model_from_plan"]

log = logging.getLogger(__name__)


class SteeringMismatchError(MissionIOError, ValueError):
    """The vehicle cannot drive the plan (a skid plan on a car-like rover); one line."""

    def __init__(self, vehicle: str, evidence: str) -> None:
        self.vehicle = vehicle
        self.evidence = evidence
        super().__init__(f"vehicle {vehicle} is a car-like rover ({evidence}) but the plan needs skid steering "
                         "(turns in place); plan with --steering car --turn-radius R")


@dataclass(frozen=True)
class NavReport:
    """What :func:`apply_nav_settings` found and did on one vehicle."""

    vehicle: str
    flavour: str
    steering: Detected
    """Skid, car or unknown, as the parameters tell."""
    steering_evidence: str
    changed: tuple[ParamChange, ...] = ()
    """Set and read back."""
    kept: tuple[ParamChange, ...] = ()
    """Differ from the plan's needs but left alone (``keep_params``)."""
    missing: tuple[str, ...] = ()
    """Settings the vehicle has no parameter for (alternatives joined by '/')."""
    checked: tuple[str, ...] = field(default=())
    """Every parameter read."""
    limits: tuple[tuple[str, float], ...] = ()
    """The vehicle's own limits as its parameters report them (:attr:`mission_io.autopilot.Autopilot.limit_params`), for the record."""

    def summary(self) -> str:
        """One line for people: what changed, what was kept, what is missing."""
        parts = []
        if self.changed:
            parts.append("set " + ", ".join(str(c) for c in self.changed))
        if self.kept:
            parts.append("kept (--keep-params) " + ", ".join(f"{c.name} {c.old:g} (plan needs {c.new:g})"
                                                            for c in self.kept))
        if not self.changed and not self.kept:
            parts.append("navigation settings already as the plan needs")
        if self.missing:
            parts.append("no parameter " + ", ".join(self.missing))
        return f"{self.vehicle}: {self.steering} steering ({self.steering_evidence}); " + "; ".join(parts)



class SpeedLimitError(MissionIOError, ValueError):
    """The plan's speed is above what the vehicle's own parameters say it can drive; one line."""


def max_speed_m_s(flavour: str, read: dict) -> tuple[float, str] | None:
    """The highest speed the vehicle's parameters allow and why, or None where they do not say."""
    return autopilot_for(flavour).max_speed_m_s(read)


def _within_vehicle_limits(name: str, model: "VehicleModel", flavour: str, read: dict,
                           settings: tuple[NavSetting, ...]) -> tuple[NavSetting, ...]:
    """Refuse a plan faster than the vehicle drives (:class:`SpeedLimitError`); the settings with
    the pivot rate capped at the vehicle's steering-rate limit (ATC_STR_RAT_MAX, 0: none)."""
    top = max_speed_m_s(flavour, read)
    if top is not None and float(model.speed_m_s) > top[0] * (1 + 1e-6):
        raise SpeedLimitError(f"vehicle {name} cannot drive the plan's {float(model.speed_m_s):g} m/s ({top[1]}); "
                              "plan slower (--speed) or calibrate its throttle")
    cap = autopilot_for(flavour).steering_rate_limit_deg_s(read)
    if cap <= 0:
        return settings
    return tuple(replace(s, value=min(s.value, cap), target=min(s.wanted, cap))
                 if s.names == ("WP_PIVOT_RATE",) else s for s in settings)


def shortest_leg_m(waypoints_xy: Iterable[Sequence[float]]) -> float | None:
    """The shortest non-zero distance between consecutive waypoints (None: fewer than two)."""
    pts = [(float(p[0]), float(p[1])) for p in waypoints_xy]
    legs = [math.dist(a, b) for a, b in zip(pts, pts[1:])]
    legs = [d for d in legs if d > 1e-6]
    return min(legs) if legs else None


def waypoint_radius_m(model: "VehicleModel", min_leg_m: float | None = None) -> float:
    """The acceptance radius for the plan: :func:`mtusp.vehicle.waypoint_radius_m`, the one rule."""
    from mtusp.vehicle import waypoint_radius_m as rule

    return rule(model, min_leg_m)


def required_settings(model: "VehicleModel", flavour: str, steering: Detected = Detected.UNKNOWN, *,
                      min_leg_m: float | None = None) -> tuple[NavSetting, ...]:
    """The settings a vehicle of ``flavour`` with ``steering`` (as detected) needs for plans made
    for ``model``. Pure: no traffic."""
    return autopilot_for(flavour).nav_settings(model, steering, waypoint_radius_m(model, min_leg_m))


def detect_steering(params: "VehicleParams", flavour: str, read: dict | None = None,
                    asked: frozenset[str] = frozenset()) -> tuple[Detected, str, dict]:
    """("skid" | "car" | "unknown", evidence for people, the parameters read) from the
    vehicle's parameters (see the module text). ``read``: values already fetched; names in
    ``asked`` that are not in ``read`` are known to be missing and not asked again."""
    got = dict(read or {})

    def fetch(names) -> dict:
        todo = [n for n in names if n not in got and n not in asked]
        if todo:
            got.update(params.read_many(todo, missing_ok=True))
        return got

    steering, evidence = autopilot_for(flavour).detect_steering(got, fetch)
    return steering, evidence, got


def check_steering(vehicle: str, model: "VehicleModel", steering: Detected, evidence: str) -> None:
    """Refuse a skid plan on a car-like rover (:class:`SteeringMismatchError`); warn when unknown."""
    if model.steering == Steering.SKID and steering == Detected.CAR:
        raise SteeringMismatchError(vehicle, evidence)
    if steering == Detected.UNKNOWN:
        log.warning("%s: steering type unknown (%s); the plan is for %s steering", vehicle, evidence, model.steering)


def apply_nav_settings(params: "VehicleParams", model: "VehicleModel", *, vehicle: str | None = None,
                       min_leg_m: float | None = None, keep_params: bool = False) -> NavReport:
    """Read the vehicle's navigation parameters, refuse a plan it cannot drive, set what differs
    from what ``model`` needs (each read back), and report it. ``keep_params``: change nothing,
    warn (logging) about each difference; the report lists them as ``kept``.

    Raises :class:`SteeringMismatchError` before anything is changed, and the errors of
    :mod:`mission_io.params` (naming parameter and vehicle) when a read or set fails.
    """
    name = vehicle or params.vehicle
    flavour = flavour_or_default(params.flavour)
    # one exchange for everything any steering could need: missing names cost one wait, not one each
    autopilot = autopilot_for(flavour)
    first = list(autopilot.steering_params)
    for st in Detected:
        first += [n for s in required_settings(model, flavour, st, min_leg_m=min_leg_m) for n in s.names]
    first += list(autopilot.limit_params)
    first = list(dict.fromkeys(first))
    read = params.read_many(first, missing_ok=True)
    steering, evidence, read = detect_steering(params, flavour, read, frozenset(first))
    check_steering(name, model, steering, evidence)
    settings = _within_vehicle_limits(name, model, flavour, read,
                                      required_settings(model, flavour, steering, min_leg_m=min_leg_m))
    changed: list[ParamChange] = []
    kept: list[ParamChange] = []
    missing: list[str] = []
    for s in settings:
        pname = next((n for n in s.names if n in read), None)
        if pname is None:
            if not s.optional:
                missing.append("/".join(s.names))
                log.warning("%s: no parameter %s (%s); left to the autopilot", name, "/".join(s.names), s.reason)
            continue
        current = read[pname]
        if s.satisfied(current.value, current.param_type):
            continue
        wanted = float(round(s.wanted)) if current.is_integer else s.wanted
        change = ParamChange(pname, current.value, wanted)
        if keep_params:
            kept.append(change)
            log.warning("%s: %s is %g, the plan needs %g (%s); kept (keep_params)", name, pname, current.value,
                        wanted, s.reason)
            continue
        echo = params.set(pname, wanted)
        changed.append(ParamChange(pname, current.value, echo.value))
    limits = tuple((n, float(read[n].value)) for n in autopilot.limit_params if n in read)
    report = NavReport(name, flavour, steering, evidence, tuple(changed), tuple(kept), tuple(missing),
                       tuple(sorted(read)), limits)
    log.info("%s", report.summary())
    return report


def model_from_plan(plan_json: dict) -> "VehicleModel":
    """The plan JSON's ``vehicle`` block (the default skid rover when absent)."""
    from mtusp.vehicle import VehicleModel

    return VehicleModel.from_json(plan_json.get("vehicle") if isinstance(plan_json, dict) else None)
