"""Sane bounds on what a plan asks of a ground rover, where the vehicle does not report its own.

The vehicle's own limits, where its autopilot reports them, are read at the upload
(:mod:`mission_io.navsettings`); these bounds hold everywhere else, so that a typo (``--speed
1e6``) never reaches an autopilot:

* speed: at most :data:`MAX_SPEED_M_S` (10 m/s, 36 km/h: beyond any survey rover's speed and
  far beyond what a waypoint radius of 0.25-0.5 m can be met at) unless a higher ``max_speed_m_s``
  is given (``--max-speed``);
* lateral acceleration: a car-steered plan's speed and turning radius need v^2 / R; at most
  :data:`MAX_LATERAL_G` (1 g: more than a tyre on dry asphalt holds);
* turning radius: at most :data:`MAX_TURN_RADIUS_M` (a plan with a larger one is a unit error);
* origin altitude (AMSL) in [:data:`MIN_ALT_M`, :data:`MAX_ALT_M`] (the Dead Sea's shore to above
  the highest road), bearing in [-360, 360] degrees: see :mod:`mission_io.geodesy`.
"""

from __future__ import annotations

import math

from mtusp.errors import PlanInputError
from mtusp.variants import Steering

__all__ = ["MAX_SPEED_M_S", "MAX_LATERAL_G", "MAX_TURN_RADIUS_M", "check_vehicle_limits", "lateral_g"]

MAX_SPEED_M_S = 10.0
MAX_LATERAL_G = 1.0
MAX_TURN_RADIUS_M = 1000.0
G_M_S2 = 9.80665


def lateral_g(speed_m_s: float, turn_radius_m: float) -> float:
    """The lateral acceleration in g of driving ``speed_m_s`` on a circle of ``turn_radius_m``."""
    return speed_m_s ** 2 / (G_M_S2 * turn_radius_m)


def check_vehicle_limits(model, max_speed_m_s: float | None = None, *, speed_name: str = "speed_m_s") -> None:
    """Refuse (:class:`PlanInputError`, one line) a vehicle block beyond the bounds above;
    ``max_speed_m_s`` replaces :data:`MAX_SPEED_M_S`."""
    limit = MAX_SPEED_M_S if max_speed_m_s is None else float(max_speed_m_s)
    if not (math.isfinite(limit) and limit > 0):
        raise PlanInputError(f"max speed {max_speed_m_s!r} m/s must be a finite number > 0")
    speed = float(model.speed_m_s)
    if speed > limit:
        raise PlanInputError(f"{speed_name} = {speed:g} m/s is above the {limit:g} m/s a ground rover is allowed"
                             + (" (--max-speed raises the bound)" if max_speed_m_s is None else " (--max-speed)"))
    tr = getattr(model, "turn_radius_m", None)
    if model.steering == Steering.CAR and tr:
        if tr > MAX_TURN_RADIUS_M:
            raise PlanInputError(f"turn_radius_m = {tr:g} m is above {MAX_TURN_RADIUS_M:g} m: a unit error?")
        g = lateral_g(speed, float(tr))
        if g > MAX_LATERAL_G:
            raise PlanInputError(f"{speed_name} = {speed:g} m/s on turn_radius_m = {tr:g} m needs {g:.2f} g of "
                                 f"lateral acceleration, above the {MAX_LATERAL_G:g} g a rover's tyres hold: "
                                 f"drive at most {math.sqrt(MAX_LATERAL_G * G_M_S2 * tr):.2f} m/s on that radius")
