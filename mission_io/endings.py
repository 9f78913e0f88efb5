"""Sending a rover home and leaving it safe: GCS side, each step acknowledged (``COMMAND_ACK``).

* :func:`return_home`: ArduPilot Rover mode RTL (11: to the closest rally point or home), PX4
  AUTO.RTL;
* :func:`disarm_vehicle`: ``MAV_CMD_COMPONENT_ARM_DISARM`` 0 (a rover stops where it is);
* :func:`end_vehicle`: what a rover does when its run ends (:class:`OnEnd`): hold (mode HOLD /
  AUTO.LOITER, :func:`mission_io.pause.pause_vehicle`), RTL, or disarm.

A refused or unanswered step raises ``MissionError`` naming it (``mission_state`` "unchanged").
"""

from __future__ import annotations

import enum
import logging

from mission_io.link import MavLink, mavutil
from mission_io.pause import pause_vehicle
from mission_io.protocol import _check_timing, _command, _compid, _flavour, _mode_params, _name

__all__ = ["OnEnd", "return_home", "disarm_vehicle", "end_vehicle"]

log = logging.getLogger(__name__)
_M = mavutil.mavlink
ROVER_MODE_RTL = 11
PX4_SUB_MODE_AUTO_RTL = 5


class OnEnd(str, enum.Enum):
    """What the rovers do when a run ends (``--on-end``)."""

    HOLD = "hold"
    RTL = "rtl"
    DISARM = "disarm"


def _acked(link: MavLink, sysid: int, step: str, command: int, params, *, timeout_s: float, retries: int,
           vehicle: str | None, heartbeat_timeout_s: float) -> None:
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, step, heartbeat_timeout_s)
        _command(link, sysid, compid, who, step, command, params(), timeout_s, retries)
    log.info("%s: %s", who, step)


def return_home(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3, vehicle: str | None = None,
                flavour: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Mode RTL (ArduPilot) / AUTO.RTL (PX4), acknowledged."""
    def params() -> tuple[float, ...]:
        return _mode_params(_flavour(link, sysid, flavour), ROVER_MODE_RTL, PX4_SUB_MODE_AUTO_RTL)
    _acked(link, sysid, "set RTL", _M.MAV_CMD_DO_SET_MODE, params, timeout_s=timeout_s, retries=retries,
           vehicle=vehicle, heartbeat_timeout_s=heartbeat_timeout_s)


def disarm_vehicle(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                   vehicle: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Disarm, acknowledged."""
    _acked(link, sysid, "disarm", _M.MAV_CMD_COMPONENT_ARM_DISARM, lambda: (0.0,), timeout_s=timeout_s,
           retries=retries, vehicle=vehicle, heartbeat_timeout_s=heartbeat_timeout_s)


def end_vehicle(link: MavLink, sysid: int, on_end: OnEnd, *, timeout_s: float = 1.0, retries: int = 3,
                vehicle: str | None = None, flavour: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Leave the rover as ``on_end`` says."""
    kw = dict(timeout_s=timeout_s, retries=retries, vehicle=vehicle, heartbeat_timeout_s=heartbeat_timeout_s)
    on_end = OnEnd(on_end)
    if on_end is OnEnd.HOLD:
        pause_vehicle(link, sysid, flavour=flavour, try_pause_command=False, **kw)
    elif on_end is OnEnd.RTL:
        return_home(link, sysid, flavour=flavour, **kw)
    else:
        disarm_vehicle(link, sysid, **kw)
