"""When a rover is where: each route's arrival times from the vehicle model, and positions in time.

A timed route (:class:`~mtusp.document.VehiclePlan` with ``times_s``) says when the vehicle
arrives at each waypoint, counted from the plan's start, and (``holds_s``) how long it waits
there after arriving; it leaves waypoint i at ``times_s[i] + holds_s[i]``.

The model (:class:`Motion`, from the plan's :class:`~mtusp.vehicle.VehicleModel`) is the one
the upload sets up on an ArduPilot Rover (docs/vehicle-model.md, "Timing"):

- **Runs.** The vehicle stops at the start, at the end, at every waypoint with a hold (a hold
  time makes ArduPilot stop there) and, for skid steering, at every corner sharper than the
  pivot angle (``WP_PIVOT_ANGLE`` 30 degrees, what ``mtusp upload`` sets). Between two stops it
  drives one rest-to-rest trapezoid: ``accel_m_s2`` (ATC_ACCEL_MAX's default 1 m/s^2) up to the
  plan's speed, cruise, the same down. Waypoints inside a run are passed at that profile's time.
- **Turns in place** (skid): a pivot of angle A at a corner takes A / ``pivot_rate_deg_s``
  (WP_PIVOT_RATE 60 deg/s) after the hold there, before the next run starts; it is counted in
  the next leg's time. A car drives its arcs (dense waypoints) at the cruise speed: the upload
  sets ATC_TURN_MAX_G so that the planned curvature needs no slowing.
- Not modelled: the pivot at the start (the heading the rover stands in is not in the plan),
  jerk limits, corner blending at fast waypoints. The separation check's tolerance window
  (:mod:`mtusp.separation`, +-20 % in time) covers such errors.

:func:`position_at` is piecewise linear in time between leaving a waypoint and arriving at the
next, standing during a hold and after the end: the one rule the check, the deconfliction and
the fleet's live prediction share.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from mtusp.document import Plan, VehiclePlan
from mtusp.errors import PlanInputError
from mtusp.variants import Steering
from mtusp.vehicle import VehicleModel

__all__ = ["ACCEL_M_S2", "PIVOT_ANGLE_DEG", "PIVOT_RATE_DEG_S", "Motion", "arrival_times_s", "departures_s",
           "position_at", "positions_at", "timed_route", "timed_plan"]

ACCEL_M_S2 = 1.0          # ATC_ACCEL_MAX's default (WP_ACCEL 0 uses it); the upload leaves both alone
PIVOT_ANGLE_DEG = 30.0    # WP_PIVOT_ANGLE as mtusp upload sets it for skid plans
PIVOT_RATE_DEG_S = 60.0   # WP_PIVOT_RATE as mtusp upload leaves or sets it
TIME_DECIMALS = 6         # times are rounded as the plan file writes them, so a round trip is exact


@dataclass(frozen=True, kw_only=True)
class Motion:
    """How a vehicle drives in time: cruise speed, acceleration, and (skid) pivot turns."""

    speed_m_s: float
    accel_m_s2: float = ACCEL_M_S2
    turns_in_place: bool = True
    pivot_angle_deg: float = PIVOT_ANGLE_DEG
    pivot_rate_deg_s: float = PIVOT_RATE_DEG_S

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "accel_m_s2", "pivot_rate_deg_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PlanInputError(f"{name} = {value!r} must be a finite number > 0")

    @staticmethod
    def of(vehicle: VehicleModel) -> "Motion":
        """The motion of the vehicle a plan was made for."""
        return Motion(speed_m_s=float(vehicle.speed_m_s), turns_in_place=vehicle.steering == Steering.SKID)


def _turn_angles_deg(wps: np.ndarray) -> np.ndarray:
    """Heading change at each waypoint (0 at both ends and around zero-length legs), degrees."""
    out = np.zeros(len(wps))
    if len(wps) < 3:
        return out
    d = np.diff(wps, axis=0)
    moving = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) > 1e-9)
    if len(moving) < 2:
        return out
    h = np.arctan2(d[moving, 1], d[moving, 0])
    turn = np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)
    out[moving[1:]] = np.degrees(turn)  # the corner is where the next moving leg starts
    return out


def _profile_times(dist_m: np.ndarray, length_m: np.ndarray, motion: Motion) -> np.ndarray:
    """Times (s) at which rest-to-rest trapezoids over ``length_m`` reach the distances ``dist_m`` (elementwise)."""
    v, a = motion.speed_m_s, motion.accel_m_s2
    length = np.asarray(length_m, dtype=float)
    d = np.clip(np.asarray(dist_m, dtype=float), 0.0, length)
    ta, da = v / a, v * v / (2 * a)
    cruise = length >= 2 * da  # reaches the cruise speed
    total = np.where(cruise, 2 * ta + (length - 2 * da) / v, 2 * np.sqrt(length / a))
    ramp = np.where(cruise, da, length / 2)   # distance of the speeding-up part
    up = np.sqrt(2 * d / a)
    down = total - np.sqrt(np.maximum(2 * (length - d) / a, 0.0))
    middle = ta + (d - da) / v
    return np.where(d <= ramp, up, np.where(cruise & (d <= length - da), middle, down))


def arrival_times_s(waypoints: np.ndarray, holds_s: Sequence[float] | None, motion: Motion) -> np.ndarray:
    """Arrival time (s from the plan's start) at each waypoint, holds and pivots included."""
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    n = len(wps)
    holds = np.zeros(n) if holds_s is None else np.asarray(holds_s, dtype=float)
    times = np.zeros(n)
    if n < 2:
        return times
    seg = np.hypot(*np.diff(wps, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    turn = _turn_angles_deg(wps)
    pivot = (turn > motion.pivot_angle_deg) if motion.turns_in_place else np.zeros(n, dtype=bool)
    stop = pivot | (holds > 0)
    stop[0] = stop[-1] = True
    stops = np.flatnonzero(stop)
    run_length = cum[stops[1:]] - cum[stops[:-1]]
    run_time = _profile_times(run_length, run_length, motion)
    wait = holds[stops[:-1]] + np.where(pivot[stops[:-1]], turn[stops[:-1]] / motion.pivot_rate_deg_s, 0.0)
    leave = np.cumsum(wait) + np.concatenate([[0.0], np.cumsum(run_time)[:-1]])  # when each run starts
    run = np.searchsorted(stops, np.arange(1, n), side="left") - 1   # the run that reaches waypoint j
    inner = _profile_times(cum[1:] - cum[stops[run]], run_length[run], motion)
    times[1:] = leave[run] + inner
    return times


def timed_route(vp: VehiclePlan, motion: Motion, holds_s: Sequence[float] | None = None) -> VehiclePlan:
    """``vp`` with ``times_s`` from ``motion`` and ``holds_s`` (None: no holds; all zero: none written)."""
    n = len(vp.waypoints)
    if holds_s is not None and len(holds_s) != n:
        raise PlanInputError(f"{vp.id}: {len(holds_s)} holds for {n} waypoints")
    holds = None if holds_s is None or not any(h > 0 for h in holds_s) else \
        tuple(round(float(h), TIME_DECIMALS) for h in holds_s)
    times = np.round(arrival_times_s(vp.waypoints, holds, motion), TIME_DECIMALS)
    return dataclasses.replace(vp, times_s=tuple(np.maximum.accumulate(times).tolist()), holds_s=holds)


def timed_plan(plan: Plan, holds: Mapping[str, Sequence[float]] | None = None,
               separation_m: float | None = None) -> Plan:
    """Every route of ``plan`` timed for its vehicle block (``holds`` per vehicle id, default none);
    ``separation_m`` recorded when given (else the plan's)."""
    motion = Motion.of(plan.vehicle)
    holds = holds or {}
    vehicles = tuple(timed_route(vp, motion, holds.get(vp.id)) for vp in plan.vehicles)
    sep = plan.separation_m if separation_m is None else float(separation_m)
    return dataclasses.replace(plan, vehicles=vehicles, separation_m=sep)


def departures_s(vp: VehiclePlan) -> np.ndarray:
    """When the vehicle leaves each waypoint: arrival plus hold."""
    times = _times(vp)
    return times + (np.asarray(vp.holds_s, dtype=float) if vp.holds_s is not None else 0.0)


def _times(vp: VehiclePlan) -> np.ndarray:
    if vp.times_s is None:
        raise PlanInputError(f"{vp.id}: the route is not timed (no times_s; plan it again, or time it with "
                             "mtusp.timing.timed_plan)")
    return np.asarray(vp.times_s, dtype=float)


def positions_at(vp: VehiclePlan, t_s: np.ndarray | Sequence[float]) -> np.ndarray:
    """Positions (n, 2) at times ``t_s`` (s from the plan's start): piecewise linear in time between
    leaving a waypoint and arriving at the next, standing during holds, before 0 and after the end."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    arr, dep = _times(vp), departures_s(vp)
    wps = vp.waypoints
    if len(wps) == 1:
        return np.repeat(wps, len(t), axis=0)
    # knots: (arr0, dep0, arr1, dep1, ...) with positions (w0, w0, w1, w1, ...); np.interp needs them sorted
    knots_t = np.stack([arr, dep], axis=1).reshape(-1)
    knots_t = np.maximum.accumulate(knots_t)
    knots_xy = np.repeat(wps, 2, axis=0)
    x = np.interp(t, knots_t, knots_xy[:, 0])
    y = np.interp(t, knots_t, knots_xy[:, 1])
    return np.stack([x, y], axis=1)


def position_at(vp: VehiclePlan, t_s: float) -> tuple[float, float]:
    """The planned position (x, y) at ``t_s`` seconds from the plan's start (see :func:`positions_at`)."""
    x, y = positions_at(vp, [t_s])[0]
    return float(x), float(y)
