"""The autopilot flavours behind one seam: ``autopilot_for(flavour)`` gives its :class:`Autopilot`.

Adding a flavour: its name in :class:`mission_io.flavour.Flavour`, one module here implementing
:class:`~mission_io.autopilot.base.Autopilot` (see :mod:`~mission_io.autopilot.px4`), listed in
:data:`AUTOPILOTS`; its test in ``tests/mission_io/autopilot/``. Everything that encodes, uploads,
starts, holds, resumes, ends or sets up a mission asks the autopilot, so nothing else changes.
"""

from __future__ import annotations

from mission_io.autopilot.ardupilot import ARDUPILOT, ArduPilot
from mission_io.autopilot.base import Autopilot, Detected, Mode, NavSetting, Step, set_mode
from mission_io.autopilot.px4 import PX4, PX4_AUTOPILOT
from mission_io.flavour import Flavour

__all__ = ["Autopilot", "Detected", "ArduPilot", "PX4", "Mode", "Step", "NavSetting", "AUTOPILOTS", "autopilot_for",
           "autopilot_of_heartbeat", "set_mode"]

AUTOPILOTS: dict[Flavour, Autopilot] = {a.flavour: a for a in (ARDUPILOT, PX4_AUTOPILOT)}


def autopilot_for(flavour: str) -> Autopilot:
    """The autopilot of ``flavour`` (an unknown name: MissionInputError, one line)."""
    return AUTOPILOTS[Flavour(flavour)]


def autopilot_of_heartbeat(mav_autopilot: int) -> Autopilot | None:
    """The autopilot a HEARTBEAT's ``autopilot`` field names, None for another one."""
    return next((a for a in AUTOPILOTS.values() if a.heartbeat_autopilot == mav_autopilot), None)
