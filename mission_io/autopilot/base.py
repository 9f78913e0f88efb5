"""The seam between mission_io and one autopilot flavour: what every :class:`Autopilot` answers.

An autopilot is described, not driven, here: its mode numbers, the acknowledged commands that
start a mission (:class:`Step`), how a mission is encoded (home at seq 0 or not, what a
waypoint keeps), which navigation parameters a plan needs and how the steering is told from
the parameters. :mod:`mission_io.protocol`, :mod:`mission_io.pause`, :mod:`mission_io.endings`,
:mod:`mission_io.items` and :mod:`mission_io.navsettings` send and encode what it says, so an
implementation imports nothing of the link and is tested without one.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping, Protocol, Sequence, runtime_checkable

from mission_io.errors import MissionInputError
from mission_io.flavour import Flavour
from mission_io.paramvalue import ParamValue, same_value

if TYPE_CHECKING:  # any object with a plan vehicle block's fields (mtusp.vehicle.VehicleModel) works
    from mtusp.vehicle import VehicleModel

__all__ = ["Mode", "Step", "NavSetting", "Autopilot", "FenceBreach", "Fetch", "set_mode", "drive_steps",
           "MAV_CMD_DO_SET_MODE", "MAV_CMD_DO_SET_MISSION_CURRENT", "MAV_CMD_COMPONENT_ARM_DISARM",
           "MAV_CMD_MISSION_START", "MAV_CMD_DO_PAUSE_CONTINUE", "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED",
           "PIVOT_ANGLE_DEG", "PIVOT_RATE_MIN_DEG_S", "PIVOT_RATE_DEG_S"]

# MAVLink numbers (common.xml), kept here so an autopilot module needs no pymavlink import.
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_PAUSE_CONTINUE = 193
MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_MISSION_START = 300
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

# What a skid plan asks of any rover: a turn sharper than this is made in place at the waypoint.
PIVOT_ANGLE_DEG = 30
PIVOT_RATE_MIN_DEG_S = 30
PIVOT_RATE_DEG_S = 60


class Mode(enum.StrEnum):
    """The modes the product puts a rover in."""

    HOLD = "hold"  # stopped where it is, the mission kept
    AUTO = "auto"  # driving its mission
    RTL = "rtl"    # driving home (or to the closest rally point)


class Detected(enum.StrEnum):
    """The steering an autopilot's parameters tell (members equal the plan's ``Steering`` values)."""

    SKID = "skid"
    CAR = "car"
    UNKNOWN = "unknown"  # the parameters do not tell


@dataclass(frozen=True)
class Step:
    """One acknowledged command: its name (for errors and logs), ``MAV_CMD``, its params."""

    name: str
    command: int
    params: tuple[float, ...]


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
        if self.rule == "at_least":
            return current >= self.value or same_value(current, self.value, param_type)
        if self.rule == "at_most":
            return current <= self.value or same_value(current, self.value, param_type)
        return same_value(current, self.value, param_type)


Fetch = Callable[[Sequence[str]], Mapping[str, ParamValue]]
"""Reads the named parameters the vehicle has (missing names left out), each at most once."""


@runtime_checkable
class Autopilot(Protocol):
    """One autopilot flavour. Implementations: :mod:`mission_io.autopilot.ardupilot`,
    :mod:`mission_io.autopilot.px4`; look one up with :func:`mission_io.autopilot.autopilot_for`."""

    flavour: Flavour
    name: str
    """For people: "ArduPilot", "PX4"."""
    heartbeat_autopilot: int
    """``HEARTBEAT.autopilot`` (MAV_AUTOPILOT) of a vehicle of this flavour; QGC's ``firmwareType``."""
    home_at_seq0: bool
    """Missions: seq 0 is the home (written by the encoder, ignored by the vehicle, not verified)."""
    writes_in_place: bool
    """An upload replaces items as they arrive: an interrupted one leaves a partial mission, and a
    longer mission can go up under a rover driving its first items (:mod:`fleet.window`). False: the
    vehicle keeps its old mission until an upload completes, and restarts a changed one from its top."""
    read_window: int
    """How many MISSION_REQUEST_INT a mission download may have outstanding: ArduPilot answers each
    request by itself (a read-back over a slow link takes a few round trips, not one per item); PX4
    answers them only in order (1)."""
    reverse: bool
    """Missions can drive backwards (``MAV_CMD_DO_SET_REVERSE``)."""
    pause_command: bool
    """Worth trying ``MAV_CMD_DO_PAUSE_CONTINUE`` before the hold mode."""
    fence_and_rally: bool
    """Keeps a fence and rally points for rovers (mission types 1 and 2, :mod:`mission_io.fence`)."""
    fence_action_param: str
    """The parameter that says what it does on a fence breach (:meth:`fence_params` sets it)."""
    param_encoding: str
    """How integer parameters travel in PARAM_VALUE's float: "cast" or "bytewise" (:mod:`mission_io.params`)."""
    reports_ekf: bool
    """Sends ``EKF_STATUS_REPORT`` (the start check reads it, :mod:`mission_io.position`)."""
    limit_params: tuple[str, ...]
    """The parameters that say what the vehicle can do (read, never set)."""
    steering_params: tuple[str, ...]
    """The parameters read first to tell its steering."""

    def mode_params(self, mode: Mode) -> tuple[float, ...]:
        """``MAV_CMD_DO_SET_MODE``'s params for ``mode``."""

    def in_mode(self, custom_mode: int, mode: Mode) -> bool:
        """Whether a heartbeat's ``custom_mode`` is ``mode``."""

    def start_steps(self, first_item: int) -> tuple[Step, ...]:
        """The acknowledged commands that start the mission from ``first_item`` (where it can)."""

    def waypoint_params(self, hold_s: float) -> tuple[float, float]:
        """(param1, param4) of a ``MAV_CMD_NAV_WAYPOINT``: the hold time and the yaw, as the vehicle
        stores them (so that a read-back compares like with like)."""

    def nav_settings(self, model: "VehicleModel", steering: str, radius_m: float) -> tuple[NavSetting, ...]:
        """The settings a vehicle with ``steering`` (as detected) needs for plans made for ``model``,
        with waypoint acceptance radius ``radius_m``."""

    def detect_steering(self, read: Mapping[str, ParamValue], fetch: Fetch) -> tuple[Detected, str]:
        """("skid" | "car" | "unknown", evidence for people) from its parameters: ``read`` holds what is
        known, ``fetch`` reads more."""

    def max_speed_m_s(self, read: Mapping[str, ParamValue]) -> tuple[float, str] | None:
        """The highest speed its parameters allow and why, or None where they do not say."""

    def steering_rate_limit_deg_s(self, read: Mapping[str, ParamValue]) -> float:
        """Its steering-rate limit as read (0: none): a pivot rate above it is capped."""

    def fence_params(self, action: "FenceBreach") -> tuple[tuple[str, float], ...]:
        """(name, value) of the parameters that arm its fence with ``action`` on a breach, in the order
        they are set: the last one arms it."""

    def fence_off(self) -> tuple[str, float]:
        """The parameter and value that keep its fence from acting while a new one goes up."""


class FenceBreach(enum.StrEnum):
    """What a vehicle does when it breaches its fence (``--fence``; ``off`` is no fence at all)."""

    REPORT = "report"  # it says so, and drives on
    RTL = "rtl"
    HOLD = "hold"


def set_mode(autopilot: Autopilot, mode: Mode) -> Step:
    """The step that puts the vehicle in ``mode``."""
    return Step(f"set {mode.name}", MAV_CMD_DO_SET_MODE, autopilot.mode_params(mode))


def drive_steps(autopilot: Autopilot) -> tuple[Step, ...]:
    """Arm, mode AUTO, ``MISSION_START``: how every flavour's start ends."""
    return (Step("arm", MAV_CMD_COMPONENT_ARM_DISARM, (1.0,)), set_mode(autopilot, Mode.AUTO),
            Step("start", MAV_CMD_MISSION_START, (0.0, 0.0)))
