"""The mock's internal modes and the HEARTBEAT base_mode flags.

The mock works with a small set of internal modes; each flavour's personality
(:mod:`fleet.mock.flavours`) translates them to and from its HEARTBEAT / SET_MODE /
MAV_CMD_DO_SET_MODE numbers (ArduPilot Rover custom modes, PX4 main/sub modes).
"""

from __future__ import annotations

MANUAL, ACRO, STEERING, HOLD, LOITER, AUTO, RTL, SMART_RTL, GUIDED, INITIALISING = (
    "MANUAL", "ACRO", "STEERING", "HOLD", "LOITER", "AUTO", "RTL", "SMART_RTL", "GUIDED", "INITIALISING")

# Modes that need an EKF position (Mode::requires_position)
NEEDS_POSITION = frozenset({AUTO, GUIDED, LOITER, RTL, SMART_RTL})

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128

