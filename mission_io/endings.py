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

from mission_io.autopilot import Mode, Step, set_mode
from mission_io.autopilot.base import MAV_CMD_COMPONENT_ARM_DISARM
from mission_io.link import MavLink
from mission_io.pause import pause_vehicle
from mission_io.protocol import _autopilot, _check_timing, _compid, _name, _steps

__all__ = ["OnEnd", "return_home", "disarm_vehicle", "end_vehicle"]

log = logging.getLogger(__name__)
DISARM = Step("disarm", MAV_CMD_COMPONENT_ARM_DISARM, (0.0,))


class OnEnd(str, enum.Enum):
    """What the rovers do when a run ends (``--on-end``)."""

    HOLD = "hold"
    RTL = "rtl"
    DISARM = "disarm"


def _acked(link: MavLink, sysid: int, step, *, timeout_s: float, retries: int, vehicle: str | None,
           heartbeat_timeout_s: float, name: str) -> None:
    """``step()`` (the :class:`~mission_io.autopilot.Step`, made once the vehicle is heard), acknowledged."""
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, name, heartbeat_timeout_s)
        _steps(link, sysid, compid, who, (step(),), timeout_s, retries)
    log.info("%s: %s", who, name)


def return_home(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3, vehicle: str | None = None,
                flavour: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Mode RTL (ArduPilot) / AUTO.RTL (PX4), acknowledged."""
    _acked(link, sysid, lambda: set_mode(_autopilot(link, sysid, flavour), Mode.RTL), timeout_s=timeout_s,
           retries=retries, vehicle=vehicle, heartbeat_timeout_s=heartbeat_timeout_s, name="set RTL")


def disarm_vehicle(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                   vehicle: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Disarm, acknowledged."""
    _acked(link, sysid, lambda: DISARM, timeout_s=timeout_s, retries=retries, vehicle=vehicle,
           heartbeat_timeout_s=heartbeat_timeout_s, name="disarm")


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
