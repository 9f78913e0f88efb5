"""ArduPilot Rover (4.x) as the product drives it.

* Modes: Rover's custom modes HOLD 4, AUTO 10, RTL 11 (``MAV_CMD_DO_SET_MODE`` param2).
* Start: Rover's ``MISSION_START`` is only "mode AUTO": a rover already in AUTO (after "Mission
  Complete", or driving the previous mission) neither restarts nor leaves the index it is at.
  So HOLD, current item ``first_item`` (1: the first after the home), arm, AUTO, ``MISSION_START``.
* Missions: seq 0 is the home (``AP_Mission`` ignores what is uploaded there); items are written
  in place as they arrive. A waypoint keeps only its hold time, in whole seconds (uint16), and
  no yaw. ``MAV_CMD_DO_SET_REVERSE`` drives backwards.
* Pause: ``MAV_CMD_DO_PAUSE_CONTINUE`` is tried first (Rover 4.7 answers it UNSUPPORTED).
* Navigation (4.7 names, :mod:`mission_io.navsettings`): ``WP_SPEED`` = the plan's speed.
  ``CRUISE_SPEED`` is left alone: with ``CRUISE_THROTTLE`` it is the rover's throttle calibration
  (the throttle that gives that speed, the speed controller's feed-forward), and a non-zero
  ``WP_SPEED`` already decides the speed in AUTO; only a rover without ``WP_SPEED`` gets
  ``CRUISE_SPEED`` set instead. ``WP_RADIUS`` = the waypoint radius. Skid plans: ``WP_PIVOT_ANGLE``
  = 30 degrees (a sharper turn is made in place at the waypoint: the planner's skid paths are
  straight legs with turns in place), ``WP_PIVOT_RATE`` at least 30 deg/s (60 when lower; 0 would
  make pivots never end). Car plans: ``PSC_POS_P`` at least :data:`CAR_POS_P` and ``PSC_VEL_P`` at
  least :data:`CAR_VEL_P` (measured on SITL, docs/sitl.md); ``ATC_TURN_MAX_G`` at least
  1.25 v^2 / (g R) for speed v and turning radius R, so the lateral-acceleration limit lets the rover
  turn as tight as planned (only set when lower). ``WP_ACCEL`` is not touched.
* Fence (:mod:`mission_io.fence`): FENCE_TYPE 4 (polygon: the polygon fence holds the circle items
  too), FENCE_ACTION (Rover's failsafe action: 0 report only, 1 RTL, 2 hold), FENCE_ENABLE 1 last;
  FENCE_ENABLE 0 while a new fence goes up.
* Steering from ``SERVO1_FUNCTION`` / ``SERVO3_FUNCTION`` (then ``SERVO2``, ``SERVO4-8``): 73 and 74
  (throttle left / right) is skid steering, anything else car-like (26 = ground steering).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping

from mission_io.autopilot.base import (MAV_CMD_DO_SET_MISSION_CURRENT, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                       PIVOT_ANGLE_DEG, PIVOT_RATE_DEG_S, PIVOT_RATE_MIN_DEG_S, Detected, FenceBreach,
                                       Fetch, Mode, NavSetting, Step, drive_steps, set_mode)
from mission_io.flavour import Flavour
from mtusp.variants import Steering
from mission_io.paramvalue import ParamValue

if TYPE_CHECKING:
    from mtusp.vehicle import VehicleModel

__all__ = ["ArduPilot", "ARDUPILOT", "ROVER_MODES", "FENCE_ACTIONS", "SKID_SERVO_FUNCTIONS", "GROUND_STEERING",
           "SERVOS_FIRST", "SERVOS_MORE", "CAR_POS_P", "CAR_VEL_P"]

ROVER_MODES = {Mode.HOLD: 4, Mode.AUTO: 10, Mode.RTL: 11}
FENCE_ACTIONS = {FenceBreach.REPORT: 0, FenceBreach.RTL: 1, FenceBreach.HOLD: 2}  # Rover's FailsafeAction
FENCE_TYPE_POLYGON = 4
SKID_SERVO_FUNCTIONS = (73, 74)  # ThrottleLeft, ThrottleRight
GROUND_STEERING = 26
SERVOS_FIRST = ("SERVO1_FUNCTION", "SERVO3_FUNCTION")
SERVOS_MORE = tuple(f"SERVO{i}_FUNCTION" for i in (2, 4, 5, 6, 7, 8))
G_M_S2 = 9.80665
TURN_G_MARGIN = 1.25
TURN_G_MAX = 10.0  # ArduPilot's range for ATC_TURN_MAX_G
# Rover's position controller for a car on a dense curved path (docs/sitl.md). At the defaults
# (PSC_POS_P 0.2, PSC_VEL_P 1.0, tuned for 5 m/s and 3 m waypoint radii) the SITL car ran up to 2.7 m
# off its path and into obstacles; PSC_POS_P 0.5 alone passed on one plan and failed on others, and
# PSC_POS_P 1.0 alone made it loop round waypoints it had missed: the velocity loop was too slow for
# the position loop above it. With the velocity loop four times the position loop's gain
# (PSC_POS_P 1.0, PSC_VEL_P 4.0) it kept within 0.25-0.56 m of five plans at 1 m/s (0.28 m at
# 0.5 m/s, 0.57 m at 2 m/s), none in an obstacle. Only ever raised.
CAR_POS_P = 1.0
CAR_VEL_P = 4.0


class ArduPilot:
    """ArduPilot Rover (see the module doc)."""

    flavour = Flavour.ARDUPILOT
    name = "ArduPilot"
    heartbeat_autopilot = 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
    home_at_seq0 = True
    writes_in_place = True
    read_window = 4  # each MISSION_REQUEST_INT answered by itself (MissionItemProtocol)
    reverse = True
    pause_command = True
    fence_and_rally = True
    fence_action_param = "FENCE_ACTION"
    param_encoding = "cast"
    reports_ekf = True
    limit_params = ("CRUISE_SPEED", "CRUISE_THROTTLE", "ATC_STR_RAT_MAX", "ATC_ACCEL_MAX")
    """The throttle model (CRUISE_SPEED is reached at CRUISE_THROTTLE percent, and the speed controller
    takes speed as linear in throttle, so full throttle gives CRUISE_SPEED x 100 / CRUISE_THROTTLE), the
    steering rate and acceleration limits."""
    steering_params = SERVOS_FIRST

    def mode_params(self, mode: Mode) -> tuple[float, ...]:
        return float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(ROVER_MODES[mode])

    def in_mode(self, custom_mode: int, mode: Mode) -> bool:
        return custom_mode == ROVER_MODES[mode]

    def start_steps(self, first_item: int) -> tuple[Step, ...]:
        # HOLD, current item first_item (0 is home), then AUTO starts the new mission from there.
        return (set_mode(self, Mode.HOLD),
                Step(f"set current item {first_item}", MAV_CMD_DO_SET_MISSION_CURRENT, (float(first_item),)),
                *drive_steps(self))

    def waypoint_params(self, hold_s: float) -> tuple[float, float]:
        # AP_Mission keeps only the hold time, in whole seconds (uint16), and no yaw.
        return float(min(round(hold_s), 65535)), 0.0

    def nav_settings(self, model: "VehicleModel", steering: str, radius_m: float) -> tuple[NavSetting, ...]:
        speed = float(model.speed_m_s)
        skid_plan = model.steering == Steering.SKID
        out = [NavSetting(("WP_SPEED", "CRUISE_SPEED"), speed, "the plan's speed"),
               NavSetting(("WP_RADIUS",), radius_m, "corner cut within the clearance and half the shortest leg")]
        if skid_plan and steering != Detected.CAR:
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
        return tuple(out)

    def detect_steering(self, read: Mapping[str, ParamValue], fetch: Fetch) -> tuple[Detected, str]:
        got = dict(read)
        for names in (SERVOS_FIRST, SERVOS_MORE):   # the rest of the outputs only when the first do not tell
            got.update(fetch(names))
            servos = {n: got[n] for n in (*SERVOS_FIRST, *SERVOS_MORE) if n in got}
            verdict = _servo_verdict(servos)
            if verdict is not None:
                break
        if not servos:
            return Detected.UNKNOWN, "no SERVOn_FUNCTION parameters"
        if verdict is None:
            verdict = Detected.CAR  # no throttle-left/right pair: steered by something other than its wheels' speeds
        shown = list(servos)
        if verdict == Detected.SKID:
            shown = [n for n in shown if int(got[n].value) in SKID_SERVO_FUNCTIONS]
        elif any(int(got[n].value) == GROUND_STEERING for n in shown):
            shown = [n for n in shown if int(got[n].value) == GROUND_STEERING] + \
                    [n for n in SERVOS_FIRST if n in got and int(got[n].value) != GROUND_STEERING]
        else:
            shown = [n for n in SERVOS_FIRST if n in got] or shown
        return verdict, ", ".join(f"{n} {int(got[n].value)}" for n in shown)

    def max_speed_m_s(self, read: Mapping[str, ParamValue]) -> tuple[float, str] | None:
        cruise, throttle = (float(read[n].value) if n in read else None for n in ("CRUISE_SPEED", "CRUISE_THROTTLE"))
        if cruise and throttle and cruise > 0 and throttle > 0:
            full = cruise * 100.0 / throttle
            return full, f"CRUISE_SPEED {cruise:g} m/s at CRUISE_THROTTLE {throttle:g} %: {full:.2f} m/s at full throttle"
        return None

    def steering_rate_limit_deg_s(self, read: Mapping[str, ParamValue]) -> float:
        return float(read["ATC_STR_RAT_MAX"].value) if "ATC_STR_RAT_MAX" in read else 0.0

    def fence_params(self, action: FenceBreach) -> tuple[tuple[str, float], ...]:
        return (("FENCE_TYPE", float(FENCE_TYPE_POLYGON)), ("FENCE_ACTION", float(FENCE_ACTIONS[FenceBreach(action)])),
                ("FENCE_ENABLE", 1.0))

    def fence_off(self) -> tuple[str, float]:
        return "FENCE_ENABLE", 0.0


def _servo_verdict(got: Mapping[str, ParamValue]) -> Detected | None:
    functions = {int(v.value) for v in got.values()}
    if all(f in functions for f in SKID_SERVO_FUNCTIONS):
        return Detected.SKID
    if GROUND_STEERING in functions:
        return Detected.CAR
    return None


ARDUPILOT = ArduPilot()
