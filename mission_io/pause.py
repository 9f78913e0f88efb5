"""Hold a vehicle where it is in the middle of its mission, and let it drive on: GCS side.

:func:`pause_vehicle` stops a driving vehicle without touching its mission, :func:`resume_vehicle`
lets it continue with the item it was driving to. Each step is acknowledged (``COMMAND_ACK``):

* **ArduPilot**: ``MAV_CMD_DO_PAUSE_CONTINUE`` (param1 0 pause, 1 continue) first. Rover 4.7
  answers it ``MAV_RESULT_UNSUPPORTED`` in every mode (measured on SITL, MANUAL, HOLD, AUTO and
  GUIDED alike; Copter and Plane implement it), so the fallback is what a rover does: mode HOLD,
  then mode AUTO to resume, which with ``MIS_RESTART`` 0 (the default) continues the mission at
  its current item, from where the rover stands. An answer other than ACCEPTED (or none) to the
  pause command falls back; the caller may remember that (``try_pause_command=False``) and go
  straight to the mode next time.
* **PX4**: its hold mode (AUTO.LOITER), then AUTO.MISSION to resume (the mission continues at
  its current item).

Both return a :class:`HoldMethod` saying how it was done; a failure of the fallback raises
``MissionError`` (``mission_state`` "unchanged").
"""

from __future__ import annotations

import enum
import logging

from mission_io.autopilot import Mode, Step, set_mode
from mission_io.autopilot.base import MAV_CMD_DO_PAUSE_CONTINUE
from mission_io.errors import MissionError
from mission_io.link import MavLink
from mission_io.protocol import _autopilot, _check_timing, _compid, _name, _steps

__all__ = ["HoldMethod", "pause_vehicle", "resume_vehicle"]

log = logging.getLogger(__name__)
PAUSE = Step("pause", MAV_CMD_DO_PAUSE_CONTINUE, (0.0,))
CONTINUE = Step("continue", MAV_CMD_DO_PAUSE_CONTINUE, (1.0,))


class HoldMethod(str, enum.Enum):
    """How a vehicle was held (or let go): the pause command, or its hold / mission mode."""

    PAUSE_COMMAND = "pause_continue"
    MODE = "mode"


def pause_vehicle(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                  vehicle: str | None = None, flavour: str | None = None, heartbeat_timeout_s: float = 3.0,
                  try_pause_command: bool = True) -> HoldMethod:
    """Stop the vehicle where it is, its mission kept (see the module doc); how it was done."""
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "pause", heartbeat_timeout_s)
        autopilot = _autopilot(link, sysid, flavour)
        if autopilot.pause_command and try_pause_command:
            try:
                _steps(link, sysid, compid, who, (PAUSE,), timeout_s, min(retries, 1))
                return HoldMethod.PAUSE_COMMAND
            except MissionError as exc:  # Rover 4.7: MAV_RESULT_UNSUPPORTED
                log.info("%s: DO_PAUSE_CONTINUE not taken (%s): holding by mode HOLD", who, exc.result)
        _steps(link, sysid, compid, who, (set_mode(autopilot, Mode.HOLD),), timeout_s, retries)
    return HoldMethod.MODE


def resume_vehicle(link: MavLink, sysid: int, method: HoldMethod, *, timeout_s: float = 1.0, retries: int = 3,
                   vehicle: str | None = None, flavour: str | None = None,
                   heartbeat_timeout_s: float = 3.0) -> HoldMethod:
    """Let a vehicle held by :func:`pause_vehicle` (with ``method``) drive on with its mission."""
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "resume", heartbeat_timeout_s)
        step = CONTINUE if method == HoldMethod.PAUSE_COMMAND else set_mode(_autopilot(link, sysid, flavour), Mode.AUTO)
        _steps(link, sysid, compid, who, (step,), timeout_s, retries)
    return method
