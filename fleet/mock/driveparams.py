"""The numbers the mock's driving model (:mod:`fleet.mock.dynamics`) runs on.

:class:`DriveParams` holds the parameters that decide how the rover drives, read from its
parameter table (:meth:`fleet.mock.params.ParamTable.drive`, ArduPilot names in the comments);
the constants are Rover's defaults and the model's free constants: the lags (``SPEED_LAG_S``,
``TURN_LAG_S``, and the car's) and the car's low-speed steering gain (``CAR_STEER_GAIN_S_M``),
fitted by ``tools/compare_mock_sitl.py`` against ArduPilot Rover SITL (docs/mock-calibration.md).
"""

from __future__ import annotations

from dataclasses import dataclass

GRAVITY_M_S2 = 9.80665
STEP_S = 0.04
POS_P = 0.2                 # PSC_POS_P's default
VEL_P = 1.0                 # PSC_VEL_P's default
STEER_SPEED_MIN_M_S = 1.0   # turn rate = lateral acceleration / max(speed, this)
STEER_RATE_MAX_DEG_S = 120.0    # ATC_STR_RAT_MAX
STEER_ACCEL_MAX_DEG_S2 = 120.0  # ATC_STR_ACC_MAX
STEER_ANGLE_P = 2.0         # ATC_STR_ANG_P (heading error to turn rate, pivots)
PIVOT_ACCURACY_DEG = 5.0
ACTIVE_S = 0.1              # the navigation counts as interrupted after this long without an update
# fitted lags (seconds): speed, turn rate; per steering type
SPEED_LAG_S, TURN_LAG_S = 0.25, 0.15
CAR_SPEED_LAG_S, CAR_TURN_LAG_S = 0.1, 0.1
CAR_STEER_GAIN_S_M, CAR_STEER_GAIN_MIN = 0.9, 0.3   # fitted: turn achieved / turn asked = 0.9 x speed, in 0.3..1


@dataclass(frozen=True)
class DriveParams:
    """The parameters that decide how the rover drives (ArduPilot names in the comments)."""

    skid: bool                          # SERVO1_FUNCTION 73 and SERVO3_FUNCTION 74
    speed_m_s: float                    # WP_SPEED, or CRUISE_SPEED when WP_SPEED is 0
    radius_m: float                     # WP_RADIUS
    accel_m_s2: float = 1.0             # WP_ACCEL, or ATC_ACCEL_MAX when WP_ACCEL is 0
    turn_max_g: float = 0.6             # ATC_TURN_MAX_G
    pivot_angle_deg: float = 60.0       # WP_PIVOT_ANGLE (skid only)
    pivot_rate_deg_s: float = 60.0      # WP_PIVOT_RATE
    turn_radius_m: float = 0.9          # TURN_RADIUS (car: its tightest circle's radius)
    speed_accel_m_s2: float = 1.0       # ATC_ACCEL_MAX: how fast the speed demand may change
    speed_lag_s: float = SPEED_LAG_S    # fitted: how quickly the speed follows its demand
    turn_lag_s: float = TURN_LAG_S      # fitted: how quickly the turn rate follows its demand
    pos_p: float = POS_P                # PSC_POS_P
    vel_p: float = VEL_P                # PSC_VEL_P

    @property
    def lat_accel_m_s2(self) -> float:
        return self.turn_max_g * GRAVITY_M_S2
