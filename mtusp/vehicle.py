"""The vehicle a plan is made for: steering, size, clearance, turning radius, speed.

This is the plan document's ``vehicle`` block. The planner shapes the paths for it
(skid: straight legs with turns in place; car: curvature at most ``1 / turn_radius_m``),
the check verifies the path this vehicle drives, and the upload sets the autopilot's
navigation parameters from it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

from mtusp.errors import PlanInputError
from mtusp.variants import Steering, choices, parse

STEERINGS = choices(Steering)
WP_RADIUS_MAX_M = 0.5   # a larger acceptance radius cuts corners beyond any clearance worth keeping
WP_RADIUS_MIN_M = 0.25  # ArduPilot Rover stops 0.15-0.30 m from a waypoint: below this it may circle it


def waypoint_radius_m(vehicle: "VehicleModel", shortest_leg_m: float | None = None) -> float:
    """The waypoint acceptance radius (ArduPilot WP_RADIUS, PX4 NAV_ACC_RAD) for paths made for ``vehicle``.

    A rover takes a waypoint as reached within this radius and turns for the next one, so at
    a corner it cuts across by up to the radius: it is at most the clearance the planner kept
    beyond the robot radius, at most half the shortest leg (a larger one counts a waypoint
    reached before the rover has turned towards it), at most 0.5 m, and never below 0.25 m.
    The one rule: the planner's check reports it and the upload sets it.
    """
    r = WP_RADIUS_MAX_M
    r = min(r, vehicle.clearance_m) if vehicle.clearance_m > 0 else WP_RADIUS_MIN_M
    if shortest_leg_m is not None and shortest_leg_m > 0:
        r = min(r, shortest_leg_m / 2)
    return round(max(r, WP_RADIUS_MIN_M), 3)


def rover_model(**fields) -> "VehicleModel":
    """A :class:`VehicleModel` for a plan a rover will drive: ``view_margin_m`` (when not given, or
    None) is the waypoint radius the upload sets for it (:func:`waypoint_radius_m`)."""
    margin = fields.pop("view_margin_m", None)
    model = VehicleModel(**fields)
    if margin is None:
        margin = waypoint_radius_m(model)
    return replace(model, view_margin_m=margin)


@dataclass(frozen=True, kw_only=True)
class VehicleModel:
    """What the paths were made for (lengths in metres, speed in m/s).

    ``robot_radius_m``: the radius the map's obstacles were inflated by before
    planning (the planning grid is the free space of the robot's centre).
    ``clearance_m``: kept beyond that between the path and the obstacles wherever
    the free space allows; the default 0.2 m is a fifth of a 1 m cell, less than
    half the 0.5 m a cell-centre path has anyway, so on a 1 m grid it pulls legs
    off the obstacle corners they graze without closing any passage the taut
    path uses. ``turn_radius_m``: the car's smallest turning radius (required
    for ``steering="car"``; ignored for skid steering, which turns in place).
    ``speed_m_s``: the cruise speed the upload sets. ``view_margin_m``: every cell is
    seen from anywhere within this distance of the waypoint that sees it (the views are
    computed for the sensor range less the margin), because a rover counts a waypoint
    reached within its acceptance radius and does not pass through the exact point; 0
    (here the default, the paper's problem) sees from the exact points. Plans for a rover
    (:func:`rover_model`: the command line, scenarios) take the waypoint radius the upload
    sets.
    """

    steering: Steering = Steering.SKID
    robot_radius_m: float = 0.0
    clearance_m: float = 0.2
    turn_radius_m: float | None = None
    speed_m_s: float = 1.0
    view_margin_m: float = 0.0
    can_reverse: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "steering", parse(Steering, self.steering, "steering"))
        for name in ("robot_radius_m", "clearance_m", "view_margin_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise PlanInputError(f"{name} = {value!r} must be a finite number >= 0")
        if not (isinstance(self.speed_m_s, (int, float)) and math.isfinite(self.speed_m_s) and self.speed_m_s > 0):
            raise PlanInputError(f"speed_m_s = {self.speed_m_s!r} must be a finite number > 0")
        if not isinstance(self.can_reverse, bool):
            raise PlanInputError(f"can_reverse = {self.can_reverse!r} must be true or false")
        if self.steering is Steering.CAR:
            tr = self.turn_radius_m
            if tr is None or not (isinstance(tr, (int, float)) and math.isfinite(tr) and tr > 0):
                raise PlanInputError(f"a car-steered vehicle needs turn_radius_m > 0 (got {tr!r})")
        elif self.turn_radius_m is not None:
            tr = self.turn_radius_m
            if not (isinstance(tr, (int, float)) and math.isfinite(tr) and tr >= 0):
                raise PlanInputError(f"turn_radius_m = {tr!r} must be a finite number >= 0 or null")

    def to_json(self) -> dict:
        """The ``vehicle`` block; ``view_margin_m`` only when it is not 0 (a block without it means 0),
        ``can_reverse`` only when false (a block without it means true)."""
        data = asdict(self)
        if not data["view_margin_m"]:
            del data["view_margin_m"]
        if data["can_reverse"]:
            del data["can_reverse"]
        return data

    def seen_range_m(self, sensor_range_m: float) -> float:
        """The range the views are computed for: ``sensor_range_m`` less the margin (refused when
        nothing would be left of it)."""
        if self.view_margin_m == 0:
            return sensor_range_m
        if not self.view_margin_m < sensor_range_m:
            raise PlanInputError(f"view_margin_m = {self.view_margin_m:g} must be less than the sensor range "
                                 f"({sensor_range_m:g} m)")
        return sensor_range_m - self.view_margin_m

    @staticmethod
    def from_json(data: dict | None) -> "VehicleModel":
        """The ``vehicle`` block of a plan JSON; a plan without one was made for the default skid rover."""
        if data is None:
            return VehicleModel()
        if not isinstance(data, dict):
            raise PlanInputError(f"the plan's 'vehicle' block must be an object, not {type(data).__name__}")
        known = set(VehicleModel.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise PlanInputError(f"unknown key {unknown[0]!r} in the plan's 'vehicle' block "
                                 f"(known: {', '.join(sorted(known))})")
        return VehicleModel(**data)
