"""Commands for one rover now, beside its mission: the coordinator asks, the bridge acts and replies.

One command so far, :class:`SkipCommand`: make the rover drive on to waypoint ``to_waypoint``
of its mission of plan ``plan_version`` (``MAV_CMD_DO_SET_MISSION_CURRENT`` on the mission
item of that waypoint), the recovery of a stalled rover (:mod:`fleet.progress`). It travels as
a Zenoh query on ``mtusp/fleet/<v>/command``; the bridge answers with a :class:`CommandReply`.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field

from fleet import keys
from fleet.errors import RecordError
from fleet.records import _decode

log = logging.getLogger(__name__)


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
        data = _decode(cls, payload)
        try:
            return cls(**data)
        except TypeError as exc:
            raise RecordError(f"SkipCommand payload: {exc}") from None


@dataclass(frozen=True, kw_only=True)
class CommandReply:
    """The bridge's answer: done (``seq``: the mission item made current) or why not."""

    vehicle: str
    ok: bool
    seq: int = -1
    error: str = ""
    time_ns: int = field(default_factory=time.time_ns)

    def to_json(self) -> bytes:
        return json.dumps(asdict(self), separators=(",", ":")).encode()

    @classmethod
    def from_json(cls, payload: bytes | str | dict) -> "CommandReply":
        data = _decode(cls, payload)
        try:
            return cls(**data)
        except TypeError as exc:
            raise RecordError(f"CommandReply payload: {exc}") from None


def send_command(session, command: SkipCommand, *, timeout_s: float) -> CommandReply:
    """Send ``command`` to its vehicle's bridge over ``session`` and wait for the reply (at most
    ``timeout_s``); a missing or garbled reply is a failed :class:`CommandReply` saying why."""
    if session is None:
        return CommandReply(vehicle=command.vehicle, ok=False, error="no Zenoh session")
    error = "no reply (bridge gone?)"
    try:
        handler = session.get(keys.command(command.vehicle), payload=command.to_json(), timeout=timeout_s)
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
