"""The autopilot flavours a mission can be encoded for, and the one default.

:class:`Flavour` is a ``StrEnum``: a member equals its name as a string (``Flavour.PX4 ==
"px4"``), so JSON, CLI choices and records keep their spelling. An unknown name is refused where
it enters: ``Flavour("px5")`` raises :class:`~mission_io.errors.MissionInputError` in one line.

:data:`DEFAULT_FLAVOUR` is what every path assumes when neither the caller nor the vehicle's
heartbeat names one (upload, download, start, hold, the bridge, the scenario file and the CLI):
ArduPilot, the autopilot the project is tested against in SITL.
"""

from __future__ import annotations

import enum

from mission_io.errors import MissionInputError

__all__ = ["Flavour", "DEFAULT_FLAVOUR", "flavour_or_default"]


class Flavour(enum.StrEnum):
    """An autopilot flavour: how missions are encoded and driven (:mod:`mission_io.autopilot`)."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"

    @classmethod
    def _missing_(cls, value: object) -> "Flavour":
        raise MissionInputError(f"flavour {value!r} is not one of {', '.join(m.value for m in cls)}")


DEFAULT_FLAVOUR = Flavour.ARDUPILOT


def flavour_or_default(*candidates: str | None) -> Flavour:
    """The first flavour given (checked), else :data:`DEFAULT_FLAVOUR`."""
    for value in candidates:
        if value:
            return Flavour(value)
    return DEFAULT_FLAVOUR
