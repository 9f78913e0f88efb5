"""Ask a vehicle for the telemetry a client needs, at the rate it needs.

ArduPilot streams its telemetry at the rates of its SRn_* parameters (Rover 4.7 SITL: 1 Hz for
everything on a fresh link), so a client that needs positions at 5 Hz must ask for them.
:func:`request_rates` sends one ``MAV_CMD_SET_MESSAGE_INTERVAL`` per message (ArduPilot and PX4
both obey it) without waiting for the acknowledgements: call it again when the vehicle comes
back after a silence (a reboot forgets the rates).
"""

from __future__ import annotations

import logging
import math
from typing import Mapping

from mission_io.errors import LinkError, MissionInputError
from mission_io.link import MAV_COMP_ID_AUTOPILOT1, MavLink

__all__ = ["request_rates", "MSG_GLOBAL_POSITION_INT", "MSG_SYS_STATUS", "MSG_MISSION_CURRENT"]

log = logging.getLogger(__name__)

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MSG_SYS_STATUS = 1
MSG_GLOBAL_POSITION_INT = 33
MSG_MISSION_CURRENT = 42


def request_rates(link: MavLink, sysid: int, rates_hz: Mapping[int, float],
                  compid: int = MAV_COMP_ID_AUTOPILOT1) -> None:
    """Ask system ``sysid`` to send message id -> rate in Hz (0: stop it); fire and forget."""
    for msg_id, hz in rates_hz.items():
        if not (isinstance(hz, (int, float)) and math.isfinite(hz) and hz >= 0):
            raise MissionInputError(f"rate {hz!r} Hz for message {msg_id} must be a number >= 0")
        interval_us = -1.0 if hz == 0 else 1e6 / hz
        try:
            link.send(link.mav.command_long_encode(sysid, compid, MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                   float(msg_id), interval_us, 0, 0, 0, 0, 0))
        except LinkError as exc:
            log.debug("system %d: could not ask for message %d: %s", sysid, msg_id, exc)
            return
    log.debug("system %d: asked for %s", sysid, dict(rates_hz))
