"""Commands for one rover now, beside its mission: the coordinator asks, the bridge acts and replies.

- :class:`SkipCommand`: make the rover drive on to waypoint ``to_waypoint`` of its mission of
  plan ``plan_version`` (``MAV_CMD_DO_SET_MISSION_CURRENT`` on the mission item of that
  waypoint), the recovery of a stalled rover (:mod:`fleet.progress`);
- :class:`HoldCommand`: hold the rover where it stands (``action`` ``hold``) or let it drive on
  with its mission (``resume``), the live separation of :mod:`fleet.livesep`; the bridge does
  it with :mod:`mission_io.pause` and says how (``method``);
- :class:`HomeCommand`: send the rover home (RTL), ``mtusp fleet home`` (:mod:`fleet.operator`).

Each travels as a Zenoh query on ``mtusp/fleet/<v>/command`` (:func:`command_from_json` tells
them apart by ``action``); the bridge answers with a :class:`CommandReply`.
"""

from __future__ import annotations

import enum
import json
import logging
import time
from dataclasses import asdict, dataclass, field

from fleet import keys
from fleet.errors import RecordError
from fleet.records import _decode, json_object

log = logging.getLogger(__name__)


def _rebuilt(cls, payload: bytes | str | dict):
    """A command record ``cls`` from its JSON payload (unknown keys ignored), or a RecordError naming it."""
    try:
        return cls(**_decode(cls, payload))
    except TypeError as exc:
        raise RecordError(f"{cls.__name__} payload: {exc}") from None


@dataclass(frozen=True, kw_only=True)
class SkipCommand:
    """Drive on to waypoint ``to_waypoint`` (an index into the plan's waypoints) of plan ``plan_version``."""

    vehicle: str
    plan_version: int
    to_waypoint: int
    action: str = "skip"

    def __post_init__(self) -> None:
        if self.action != "skip":
            raise RecordError(f"command action {self.action!r} is not understood (only 'skip')")
        if not isinstance(self.to_waypoint, int) or self.to_waypoint < 0:
            raise RecordError(f"skip command to_waypoint={self.to_waypoint!r} must be an integer >= 0")

    def to_json(self) -> bytes:
        return json.dumps(asdict(self), separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "SkipCommand":
        return _rebuilt(cls, payload)


class HoldAction(enum.StrEnum):
    HOLD = "hold"
    RESUME = "resume"


@dataclass(frozen=True, kw_only=True)
class HoldCommand:
    """Hold the rover where it stands, its mission kept (``hold``), or let it drive on (``resume``)."""

    vehicle: str
    action: HoldAction
    reason: str = ""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "action", HoldAction(self.action))
        except ValueError:
            raise RecordError(f"hold command action {self.action!r} must be 'hold' or 'resume'") from None

    def to_json(self) -> bytes:
        return json.dumps({"vehicle": self.vehicle, "action": self.action.value, "reason": self.reason},
                          separators=(",", ":")).encode()


@dataclass(frozen=True, kw_only=True)
class HomeCommand:
    """Send the rover home: RTL (``mtusp fleet home``); the bridge does it with :mod:`mission_io.endings`."""

    vehicle: str
    reason: str = ""
    action: str = "home"

    def __post_init__(self) -> None:
        if self.action != "home":
            raise RecordError(f"home command action {self.action!r} must be 'home'")

    def to_json(self) -> bytes:
        return json.dumps(asdict(self), separators=(",", ":")).encode()


def command_from_json(payload: bytes | str | dict) -> SkipCommand | HoldCommand | HomeCommand:
    """The command of a ``mtusp/fleet/<v>/command`` payload, told apart by its ``action``."""
    payload = json_object(payload, "command")
    action = payload.get("action")
    kind = _BY_ACTION.get(action) if isinstance(action, str) else None
    return _rebuilt(kind or SkipCommand, payload)


_BY_ACTION = {"home": HomeCommand, **{a.value: HoldCommand for a in HoldAction}}


def wait_of(payload: bytes | str | dict) -> float | None:
    """How long the sender of a command payload waits for its reply (``wait_s``), None if it does not say."""
    wait = json_object(payload, "command").get("wait_s")
    return float(wait) if isinstance(wait, (int, float)) and wait > 0 else None


@dataclass(frozen=True, kw_only=True)
class CommandReply:
    """The bridge's answer: done (``seq``: the mission item made current by a skip; ``method``: how a
    hold or resume was done, a :class:`mission_io.pause.HoldMethod` value) or why not."""

    vehicle: str
    ok: bool
    seq: int = -1
    error: str = ""
    method: str = ""
    time_ns: int = field(default_factory=time.time_ns)

    def to_json(self) -> bytes:
        return json.dumps(asdict(self), separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "CommandReply":
        return _rebuilt(cls, payload)


def send_command(session, command: SkipCommand | HoldCommand | HomeCommand, *, timeout_s: float) -> CommandReply:
    """Send ``command`` to its vehicle's bridge over ``session`` and wait for the reply (at most
    ``timeout_s``); a missing or garbled reply is a failed :class:`CommandReply` saying why.

    The payload carries ``wait_s`` (``timeout_s``): a bridge that cannot begin the command in time
    (its link busy with an upload) does not do it at all, so that a command we gave up on does not
    take effect later behind our back (:func:`wait_of`)."""
    if session is None:
        return CommandReply(vehicle=command.vehicle, ok=False, error="no Zenoh session")
    error = "no reply (bridge gone?)"
    try:
        payload = json.dumps({**json.loads(command.to_json()), "wait_s": float(timeout_s)}, separators=(",", ":"))
        handler = session.get(keys.command(command.vehicle), payload=payload, timeout=timeout_s)
        for r in handler:
            if r.ok is not None:
                try:
                    return CommandReply.from_json(r.ok.payload.to_bytes())
                except RecordError as exc:
                    error = str(exc)
            else:
                error = r.err.payload.to_string()
    except Exception as exc:  # the session may be closing
        error = f"{type(exc).__name__}: {exc}"
    return CommandReply(vehicle=command.vehicle, ok=False, error=error)
