"""The autopilot settings a plan's vehicle block needs, and putting them on a vehicle.

A plan is made for a :class:`mtusp.vehicle.VehicleModel` (steering, clearance, turning
radius, speed). Whether the rover drives that plan depends on a few autopilot parameters
that decide how it tracks the path; :func:`required_settings` says which and what they
must be (pure), :func:`apply_nav_settings` reads them on one vehicle, refuses a plan the
vehicle cannot drive, sets what differs (PARAM_SET, read back) and reports what changed.

ArduPilot Rover (4.7 names):

* ``WP_SPEED`` = the plan's speed. ``CRUISE_SPEED`` is left alone: with
  ``CRUISE_THROTTLE`` it is the rover's throttle calibration (the throttle that gives that
  speed, the speed controller's feed-forward), and a non-zero ``WP_SPEED`` already decides
  the speed in AUTO. Only a rover without ``WP_SPEED`` gets ``CRUISE_SPEED`` set instead.
* ``WP_RADIUS`` = :func:`waypoint_radius_m`: the rover takes a waypoint as reached within
  this radius and turns for the next one, so at a corner it cuts across by up to the
  radius. It is at most the plan's clearance (the margin the planner kept beyond the robot
  radius) and at most half the shortest leg (a larger radius makes a waypoint count as
  reached before the rover got near it, cutting two corners at once), never above 0.5 m
  nor below 0.25 m (closer than that the EKF position and the stop accuracy of a rover at
  1 m/s, 0.15-0.30 m on SITL, make a waypoint hard to reach at all).
* skid plans: ``WP_PIVOT_ANGLE`` = 30 degrees: a turn sharper than that is made in place
  at the waypoint (the planner's skid paths are straight legs with turns in place);
  ``WP_PIVOT_RATE`` at least 30 deg/s (60 when lower; 0 would make pivots never end).
* car plans: ``PSC_POS_P`` at least :data:`CAR_POS_P` and ``PSC_VEL_P`` at least
  :data:`CAR_VEL_P` (the car's position and velocity loops, measured on SITL, docs/sitl.md);
  ``ATC_TURN_MAX_G`` at least 1.25 v^2 / (g R) for speed v and turning radius
  R, so the lateral-acceleration limit lets the rover turn as tight as planned (only set
  when lower). ``WP_ACCEL`` is not touched (0: the attitude controller's limit).
* steering: ``SERVO1_FUNCTION`` / ``SERVO3_FUNCTION`` (then ``SERVO2``, ``SERVO4-8``):
  73 and 74 (throttle left / right) is skid steering, anything else car-like
  (26 = ground steering).

PX4 (rover modules of 1.16+, with the older rover_pos_control names as fallbacks):

* ``RO_SPEED_LIM`` (the speed in missions without a speed command), else ``GND_SPEED_TRIM``;
* ``NAV_ACC_RAD`` = the same waypoint radius; Ackermann: ``RA_ACC_RAD_MAX`` = that radius
  too (no corner cutting beyond it);
* differential (skid) plans: ``RD_TRANS_DRV_TRN`` = 30 degrees in radians (the heading
  error above which the rover stops and turns on the spot);
* steering: ``CA_AIRFRAME`` 5 = Ackermann (car), 6 = differential, 13 = mecanum (both turn
  in place). Names a vehicle lacks are skipped and reported as missing.

A car plan on a skid rover is fine (it can drive any curve); a skid plan on a car rover is
refused with one line. Steering that cannot be told from the parameters is not refused
(logged as a warning).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Iterable, Sequence

from mission_io.errors import MissionInputError, MissionIOError
from mission_io.flavour import Flavour, flavour_or_default

if TYPE_CHECKING:  # mtusp is not imported at run time here (it is heavy); any object with these fields works
    from mtusp.vehicle import VehicleModel

    from mission_io.params import VehicleParams

__all__ = ["NavSetting", "ParamChange", "NavReport", "SteeringMismatchError", "SpeedLimitError", "required_settings",
           "max_speed_m_s", "LIMIT_PARAMS",
           "waypoint_radius_m", "shortest_leg_m", "detect_steering", "check_steering", "apply_nav_settings",
           "model_from_plan"]

log = logging.getLogger(__name__)

G_M_S2 = 9.80665
PIVOT_ANGLE_DEG = 30
PIVOT_RATE_MIN_DEG_S = 30
PIVOT_RATE_DEG_S = 60
TURN_G_MARGIN = 1.25
TURN_G_MAX = 10.0  # ArduPilot's range for ATC_TURN_MAX_G

SKID_SERVO_FUNCTIONS = (73, 74)  # ThrottleLeft, ThrottleRight
GROUND_STEERING = 26
ARDUPILOT_SERVOS_FIRST = ("SERVO1_FUNCTION", "SERVO3_FUNCTION")
ARDUPILOT_SERVOS_MORE = tuple(f"SERVO{i}_FUNCTION" for i in (2, 4, 5, 6, 7, 8))
PX4_AIRFRAMES = {5: ("car", "Rover (Ackermann)"), 6: ("skid", "Rover (Differential)"),
                 13: ("skid", "Rover (Mecanum)")}


class SteeringMismatchError(MissionIOError, ValueError):
    """The vehicle cannot drive the plan (a skid plan on a car-like rover); one line."""

    def __init__(self, vehicle: str, evidence: str) -> None:
        self.vehicle = vehicle
        self.evidence = evidence
        super().__init__(f"vehicle {vehicle} is a car-like rover ({evidence}) but the plan needs skid steering "
                         "(turns in place); plan with --steering car --turn-radius R")


@dataclass(frozen=True)
class NavSetting:
    """One parameter the plan needs: ``names`` are alternatives (the first the vehicle has
    is used); ``rule`` "equal" (exactly ``value``), "at_least" or "at_most" (``value`` is
    the bound; a vehicle outside it gets ``target``)."""

    names: tuple[str, ...]
    value: float
    reason: str
    rule: str = "equal"
    target: float | None = None
    optional: bool = False
    """Not every firmware has it: missing is not worth a warning."""

    def __post_init__(self) -> None:
        if self.rule not in ("equal", "at_least", "at_most"):
            raise MissionInputError(f"NavSetting rule {self.rule!r}")

    @property
    def wanted(self) -> float:
        return self.value if self.target is None else self.target

    def satisfied(self, current: float, param_type: int) -> bool:
        from mission_io.params import same_value

        if self.rule == "at_least":
            return current >= self.value or same_value(current, self.value, param_type)
        if self.rule == "at_most":
            return current <= self.value or same_value(current, self.value, param_type)
        return same_value(current, self.value, param_type)


@dataclass(frozen=True)
class ParamChange:
    """A parameter that differed from what the plan needs: its value before and the plan's."""

    name: str
    old: float
    new: float

    def __str__(self) -> str:
        return f"{self.name} {self.old:g} -> {self.new:g}"


@dataclass(frozen=True)
class NavReport:
    """What :func:`apply_nav_settings` found and did on one vehicle."""

    vehicle: str
    flavour: str
    steering: str
    """"skid", "car" or "unknown", as the parameters tell."""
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
    """The vehicle's own limits as its parameters report them (:data:`LIMIT_PARAMS`), for the record."""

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


LIMIT_PARAMS = {"ardupilot": ("CRUISE_SPEED", "CRUISE_THROTTLE", "ATC_STR_RAT_MAX", "ATC_ACCEL_MAX"),
                "px4": ("RO_MAX_THR_SPEED", "RO_YAW_RATE_LIM", "RO_ACCEL_LIM")}
"""The parameters that say what a vehicle can do (read, never set): ArduPilot's throttle model
(CRUISE_SPEED is reached at CRUISE_THROTTLE percent, and the speed controller takes speed as
linear in throttle, so full throttle gives CRUISE_SPEED x 100 / CRUISE_THROTTLE), its steering
rate and acceleration limits; PX4's speed at full throttle, yaw rate and acceleration limits."""


class SpeedLimitError(MissionIOError, ValueError):
    """The plan's speed is above what the vehicle's own parameters say it can drive; one line."""


def max_speed_m_s(flavour: str, read: dict) -> tuple[float, str] | None:
    """The highest speed the vehicle's parameters allow and why, or None where they do not say."""
    def value(name):
        return float(read[name].value) if name in read else None

    if flavour == "px4":
        full = value("RO_MAX_THR_SPEED")
        return (full, f"RO_MAX_THR_SPEED {full:g} m/s") if full and full > 0 else None
    cruise, throttle = value("CRUISE_SPEED"), value("CRUISE_THROTTLE")
    if cruise and throttle and cruise > 0 and throttle > 0:
        full = cruise * 100.0 / throttle
        return full, f"CRUISE_SPEED {cruise:g} m/s at CRUISE_THROTTLE {throttle:g} %: {full:.2f} m/s at full throttle"
    return None


def _within_vehicle_limits(name: str, model: "VehicleModel", flavour: str, read: dict,
                           settings: tuple[NavSetting, ...]) -> tuple[NavSetting, ...]:
    """Refuse a plan faster than the vehicle drives (:class:`SpeedLimitError`); the settings with
    the pivot rate capped at the vehicle's steering-rate limit (ATC_STR_RAT_MAX, 0: none)."""
    top = max_speed_m_s(flavour, read)
    if top is not None and float(model.speed_m_s) > top[0] * (1 + 1e-6):
        raise SpeedLimitError(f"vehicle {name} cannot drive the plan's {float(model.speed_m_s):g} m/s ({top[1]}); "
                              "plan slower (--speed) or calibrate its throttle")
    cap = float(read["ATC_STR_RAT_MAX"].value) if "ATC_STR_RAT_MAX" in read else 0.0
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


# Rover's position controller for a car on a dense curved path (docs/sitl.md). At the defaults
# (PSC_POS_P 0.2, PSC_VEL_P 1.0, tuned for 5 m/s and 3 m waypoint radii) the SITL car ran up to 2.7 m
# off its path and into obstacles; PSC_POS_P 0.5 alone passed on one plan and failed on others, and
# PSC_POS_P 1.0 alone made it loop round waypoints it had missed: the velocity loop was too slow for
# the position loop above it. With the velocity loop four times the position loop's gain
# (PSC_POS_P 1.0, PSC_VEL_P 4.0) it kept within 0.25-0.56 m of five plans at 1 m/s (0.28 m at
# 0.5 m/s, 0.57 m at 2 m/s), none in an obstacle. Only ever raised.
CAR_POS_P = 1.0
CAR_VEL_P = 4.0


def waypoint_radius_m(model: "VehicleModel", min_leg_m: float | None = None) -> float:
    """The acceptance radius for the plan: :func:`mtusp.vehicle.waypoint_radius_m`, the one rule."""
    from mtusp.vehicle import waypoint_radius_m as rule

    return rule(model, min_leg_m)


def required_settings(model: "VehicleModel", flavour: str, steering: str = "unknown", *,
                      min_leg_m: float | None = None) -> tuple[NavSetting, ...]:
    """The settings a vehicle of ``flavour`` with ``steering`` (as detected) needs for plans made
    for ``model``. Pure: no traffic."""
    flavour = Flavour(flavour)
    radius = waypoint_radius_m(model, min_leg_m)
    speed = float(model.speed_m_s)
    skid_plan = model.steering == "skid"
    out: list[NavSetting] = []
    if flavour == "ardupilot":
        out.append(NavSetting(("WP_SPEED", "CRUISE_SPEED"), speed, "the plan's speed"))
        out.append(NavSetting(("WP_RADIUS",), radius, "corner cut within the clearance and half the shortest leg"))
        if skid_plan and steering != "car":
            out.append(NavSetting(("WP_PIVOT_ANGLE",), PIVOT_ANGLE_DEG, "turns sharper than this in place"))
            out.append(NavSetting(("WP_PIVOT_RATE",), PIVOT_RATE_MIN_DEG_S, "pivots that end", rule="at_least",
                                  target=PIVOT_RATE_DEG_S))
        if not skid_plan and model.turn_radius_m:
            need = min(TURN_G_MAX, TURN_G_MARGIN * speed ** 2 / (G_M_S2 * float(model.turn_radius_m)))
            out.append(NavSetting(("ATC_TURN_MAX_G",), round(need, 3), "lateral acceleration for the turning radius",
                                  rule="at_least"))
            out.append(NavSetting(("PSC_POS_P",), CAR_POS_P, "the car pulls back onto dense curved paths",
                                  rule="at_least"))
            out.append(NavSetting(("PSC_VEL_P",), CAR_VEL_P, "a velocity loop fast enough for that position gain",
                                  rule="at_least"))
    else:
        out.append(NavSetting(("RO_SPEED_LIM", "GND_SPEED_TRIM"), speed, "the plan's speed"))
        out.append(NavSetting(("NAV_ACC_RAD",), radius, "corner cut within the clearance and half the shortest leg"))
        if steering == "car":
            out.append(NavSetting(("RA_ACC_RAD_MAX",), radius, "no corner cutting beyond the waypoint radius",
                                  optional=True))
        if skid_plan and steering != "car":
            out.append(NavSetting(("RD_TRANS_DRV_TRN",), round(math.radians(PIVOT_ANGLE_DEG), 4),
                                  "turns sharper than this on the spot", optional=True))
    return tuple(out)


def detect_steering(params: "VehicleParams", flavour: str, read: dict | None = None,
                    asked: frozenset[str] = frozenset()) -> tuple[str, str, dict]:
    """("skid" | "car" | "unknown", evidence for people, the parameters read) from the
    vehicle's parameters (see the module text). ``read``: values already fetched; names in
    ``asked`` that are not in ``read`` are known to be missing and not asked again."""
    got = dict(read or {})

    def fetch(names) -> None:
        todo = [n for n in names if n not in got and n not in asked]
        if todo:
            got.update(params.read_many(todo, missing_ok=True))

    if flavour == "px4":
        fetch(["CA_AIRFRAME"])
        if "CA_AIRFRAME" not in got:
            return "unknown", "no CA_AIRFRAME parameter", got
        value = int(got["CA_AIRFRAME"].value)
        steering, what = PX4_AIRFRAMES.get(value, ("unknown", "not a rover airframe"))
        return steering, f"CA_AIRFRAME {value}: {what}", got
    fetch(ARDUPILOT_SERVOS_FIRST)
    servos = {n: got[n] for n in (*ARDUPILOT_SERVOS_FIRST, *ARDUPILOT_SERVOS_MORE) if n in got}
    verdict = _servo_verdict(servos)
    if verdict is None:
        fetch(ARDUPILOT_SERVOS_MORE)
        servos = {n: got[n] for n in (*ARDUPILOT_SERVOS_FIRST, *ARDUPILOT_SERVOS_MORE) if n in got}
        verdict = _servo_verdict(servos)
    if not servos:
        return "unknown", "no SERVOn_FUNCTION parameters", got
    if verdict is None:
        verdict = "car"  # no throttle-left/right pair: steered by something other than its wheels' speeds
    shown = list(servos)
    if verdict == "skid":
        shown = [n for n in shown if int(got[n].value) in SKID_SERVO_FUNCTIONS]
    elif any(int(got[n].value) == GROUND_STEERING for n in shown):
        shown = [n for n in shown if int(got[n].value) == GROUND_STEERING] + \
                [n for n in ARDUPILOT_SERVOS_FIRST if n in got and int(got[n].value) != GROUND_STEERING]
    else:
        shown = [n for n in ARDUPILOT_SERVOS_FIRST if n in got] or shown
    return verdict, ", ".join(f"{n} {int(got[n].value)}" for n in shown), got


def _servo_verdict(got: dict) -> str | None:
    functions = {int(v.value) for v in got.values()}
    if all(f in functions for f in SKID_SERVO_FUNCTIONS):
        return "skid"
    if GROUND_STEERING in functions:
        return "car"
    return None


def check_steering(vehicle: str, model: "VehicleModel", steering: str, evidence: str) -> None:
    """Refuse a skid plan on a car-like rover (:class:`SteeringMismatchError`); warn when unknown."""
    if model.steering == "skid" and steering == "car":
        raise SteeringMismatchError(vehicle, evidence)
    if steering == "unknown":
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
    first = ["CA_AIRFRAME"] if flavour == "px4" else list(ARDUPILOT_SERVOS_FIRST)
    for st in ("skid", "car", "unknown"):
        first += [n for s in required_settings(model, flavour, st, min_leg_m=min_leg_m) for n in s.names]
    first += list(LIMIT_PARAMS.get(flavour, ()))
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
    limits = tuple((n, float(read[n].value)) for n in LIMIT_PARAMS.get(flavour, ()) if n in read)
    report = NavReport(name, flavour, steering, evidence, tuple(changed), tuple(kept), tuple(missing),
                       tuple(sorted(read)), limits)
    log.info("%s", report.summary())
    return report


def model_from_plan(plan_json: dict) -> "VehicleModel":
    """The plan JSON's ``vehicle`` block (the default skid rover when absent)."""
    from mtusp.vehicle import VehicleModel

    return VehicleModel.from_json(plan_json.get("vehicle") if isinstance(plan_json, dict) else None)
