"""PX4 (rover modules of 1.16+) as the product drives it.

* Modes: main mode AUTO (4) with the sub-modes LOITER 3 (its hold), MISSION 4, RTL 5; a
  heartbeat's ``custom_mode`` carries the main mode in bits 16-23, the sub-mode in 24-31.
* Start: arm, AUTO.MISSION, ``MISSION_START`` (a mission starts from its first item).
* Missions: no home item; an upload is stored when its last item arrives (an interrupted one
  leaves the old mission whole) and a changed mission restarts from its start. A waypoint keeps
  its hold time as given and yaw NaN (unchanged). No reverse.
* Parameters: an integer's bytes travel in the float ("bytewise").
* Fence (:mod:`mission_io.fence`): the mission protocol's fence and rally items (mission types 1 and
  2, as ArduPilot's); no enable parameter: a stored fence acts as ``GF_ACTION`` says (0 none,
  1 warning, 2 hold mode, 3 return mode), set last; ``GF_ACTION`` 0 while a new fence goes up.
* Navigation (:mod:`mission_io.navsettings`): ``RO_SPEED_LIM`` (else the older ``GND_SPEED_TRIM``),
  ``NAV_ACC_RAD``; Ackermann ``RA_ACC_RAD_MAX`` (no corner cutting beyond the radius); differential
  (skid) plans ``RD_TRANS_DRV_TRN`` (the heading error above which it turns on the spot). Steering
  from ``CA_AIRFRAME``: 5 Ackermann (car), 6 differential, 13 mecanum (both turn in place).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Mapping

from mission_io.autopilot.base import (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PIVOT_ANGLE_DEG, Detected, FenceBreach, Fetch,
                                       Mode, NavSetting, Step, drive_steps)
from mission_io.flavour import Flavour
from mtusp.variants import Steering
from mission_io.paramvalue import ParamValue

if TYPE_CHECKING:
    from mtusp.vehicle import VehicleModel

__all__ = ["PX4", "PX4_AUTOPILOT", "MAIN_MODE_AUTO", "AUTO_SUB_MODES", "AIRFRAMES", "GF_ACTIONS"]

MAIN_MODE_AUTO = 4
AUTO_SUB_MODES = {Mode.HOLD: 3, Mode.AUTO: 4, Mode.RTL: 5}  # AUTO.LOITER, AUTO.MISSION, AUTO.RTL
GF_ACTIONS = {FenceBreach.REPORT: 1, FenceBreach.HOLD: 2, FenceBreach.RTL: 3}  # warning, hold mode, return mode
GF_ACTION_NONE = 0
AIRFRAMES = {5: (Detected.CAR, "Rover (Ackermann)"), 6: (Detected.SKID, "Rover (Differential)"),
             13: (Detected.SKID, "Rover (Mecanum)")}


class PX4:
    """PX4 rovers (see the module doc)."""

    flavour = Flavour.PX4
    name = "PX4"
    heartbeat_autopilot = 12  # MAV_AUTOPILOT_PX4
    home_at_seq0 = False
    writes_in_place = False
    read_window = 1  # requests answered in order only
    reverse = False
    pause_command = False
    fence_and_rally = True
    fence_action_param = "GF_ACTION"
    param_encoding = "bytewise"
    reports_ekf = False
    limit_params = ("RO_MAX_THR_SPEED", "RO_YAW_RATE_LIM", "RO_ACCEL_LIM")
    """The speed at full throttle, the yaw rate and acceleration limits."""
    steering_params = ("CA_AIRFRAME",)

    def mode_params(self, mode: Mode) -> tuple[float, ...]:
        return float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(MAIN_MODE_AUTO), float(AUTO_SUB_MODES[mode])

    def in_mode(self, custom_mode: int, mode: Mode) -> bool:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return main == MAIN_MODE_AUTO and sub == AUTO_SUB_MODES[mode]

    def start_steps(self, first_item: int) -> tuple[Step, ...]:
        return drive_steps(self)

    def waypoint_params(self, hold_s: float) -> tuple[float, float]:
        return float(hold_s), math.nan

    def nav_settings(self, model: "VehicleModel", steering: str, radius_m: float) -> tuple[NavSetting, ...]:
        out = [NavSetting(("RO_SPEED_LIM", "GND_SPEED_TRIM"), float(model.speed_m_s), "the plan's speed"),
               NavSetting(("NAV_ACC_RAD",), radius_m, "corner cut within the clearance and half the shortest leg")]
        if steering == Detected.CAR:
            out.append(NavSetting(("RA_ACC_RAD_MAX",), radius_m, "no corner cutting beyond the waypoint radius",
                                  optional=True))
        if model.steering == Steering.SKID and steering != Detected.CAR:
            out.append(NavSetting(("RD_TRANS_DRV_TRN",), round(math.radians(PIVOT_ANGLE_DEG), 4),
                                  "turns sharper than this on the spot", optional=True))
        return tuple(out)

    def detect_steering(self, read: Mapping[str, ParamValue], fetch: Fetch) -> tuple[Detected, str]:
        got = dict(read)
        got.update(fetch(self.steering_params))
        if "CA_AIRFRAME" not in got:
            return Detected.UNKNOWN, "no CA_AIRFRAME parameter"
        value = int(got["CA_AIRFRAME"].value)
        steering, what = AIRFRAMES.get(value, (Detected.UNKNOWN, "not a rover airframe"))
        return steering, f"CA_AIRFRAME {value}: {what}"

    def max_speed_m_s(self, read: Mapping[str, ParamValue]) -> tuple[float, str] | None:
        full = float(read["RO_MAX_THR_SPEED"].value) if "RO_MAX_THR_SPEED" in read else None
        return (full, f"RO_MAX_THR_SPEED {full:g} m/s") if full and full > 0 else None

    def steering_rate_limit_deg_s(self, read: Mapping[str, ParamValue]) -> float:
        return 0.0  # the pivot settings it gets have no rate

    def fence_params(self, action: FenceBreach) -> tuple[tuple[str, float], ...]:
        return (("GF_ACTION", float(GF_ACTIONS[FenceBreach(action)])),)

    def fence_off(self) -> tuple[str, float]:
        return "GF_ACTION", float(GF_ACTION_NONE)


PX4_AUTOPILOT = PX4()
