"""The exception tree of :mod:`mission_io`: every error names what went wrong and where.

``MissionIOError`` derives from ``RuntimeError`` so the CLI reports it as one line.
Errors about bad input (a plan, a file, an origin) also derive from ``ValueError``;
a protocol step that got no answer also derives from ``TimeoutError``.
"""

from __future__ import annotations

import enum


class MissionIOError(RuntimeError):
    """Base of every error :mod:`mission_io` raises."""


class MissionInputError(MissionIOError, ValueError):
    """A plan, origin, mission or argument that cannot be converted."""


class MissionFileError(MissionInputError):
    """A ``.plan`` or ``QGC WPL 110`` file that cannot be read or written."""


class LinkError(MissionIOError):
    """A MAVLink connection that cannot be opened, or a vehicle that is not there."""


class NotReachedError(LinkError):
    """The vehicle's link could not be opened (a refused TCP connection, an unknown host)."""


class NoHeartbeatError(LinkError, TimeoutError):
    """No HEARTBEAT from the system asked for within the timeout."""


class MissionState(enum.StrEnum):
    """What is known about the mission on a vehicle after a failed step (``MissionError.mission_state``).

    A member equals its old string (``MissionState.CLEARED == "cleared"``); an unknown one raises
    :class:`MissionInputError` in one line."""

    UNCHANGED = "unchanged"   # the vehicle holds the mission it had before
    CLEARED = "cleared"       # the partial mission was cleared: re-upload it
    UNKNOWN = "unknown"       # nothing known (ArduPilot does not roll back a rejected upload)

    @classmethod
    def _missing_(cls, value: object) -> "MissionState":
        raise MissionInputError(f"mission state {value!r} is not one of {', '.join(m.value for m in cls)}")


class MissionError(MissionIOError):
    """A mission protocol step on one vehicle failed.

    ``vehicle`` names the vehicle (its id, or ``system N``), ``step`` the protocol step
    (``upload``, ``verify``, ``download``, ``clear``, ``arm``, ``set AUTO``, ``start``),
    ``result`` the MAVLink result (``MAV_MISSION_DENIED``, ``MAV_RESULT_DENIED``) or what
    was awaited (``timeout waiting for MISSION_REQUEST 7``). ``mission_state`` says what
    is known about the mission on the vehicle afterwards, a :class:`MissionState`
    (ArduPilot does not roll back a rejected upload).
    """

    def __init__(self, vehicle: str, step: str, result: str, *, mission_state: str = MissionState.UNKNOWN,
                 detail: str = "") -> None:
        self.vehicle = vehicle
        self.step = step
        self.result = result
        self.mission_state = mission_state = MissionState(mission_state)
        self.detail = detail
        text = f"{vehicle}: {step} failed: {result}"
        if detail:
            text += f" ({detail})"
        if step in ("upload", "verify"):
            if mission_state is MissionState.CLEARED:
                text += "; the vehicle's mission was cleared, re-upload it"
            elif mission_state is MissionState.UNKNOWN:
                text += "; the vehicle's mission is now unknown, clear it or re-upload"
        super().__init__(text)


class MissionTimeoutError(MissionError, TimeoutError):
    """A protocol step got no answer after all its retries."""


class UploadInterrupted(KeyboardInterrupt):
    """A signal (Ctrl-C, SIGTERM) ended an upload; every vehicle was left with no partial mission.

    ``args[0]`` is the signal number (as the CLI's own interrupt carries it), ``summary`` one line
    saying what each vehicle holds now, ``states`` vehicle -> ``mission_state``."""

    def __init__(self, signum: int, summary: str, states: dict[str, str], outcomes: dict | None = None) -> None:
        super().__init__(signum)
        self.summary = summary
        self.states = states
        self.outcomes = outcomes or {}
        """Vehicle -> ``FleetOutcome`` of the vehicles that got that far (their parameter changes)."""
