"""The assignment RPC: each vehicle's mission sent as a Zenoh query, the bridge's reply read back.

One round sends every assignment at once (parallel queries on ``mtusp/fleet/<v>/mission``),
then waits for each reply: held (uploaded, verified, started) or failed, with the bridge's
error or why no reply came. Each send and each answer is published on the event bus
(``AssignmentSent``, ``AssignmentHeld``, ``AssignmentFailed``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable, Sequence

from fleet import keys
from fleet.errors import RecordError
from fleet.events import AssignmentFailed, AssignmentHeld, AssignmentSent, FleetEvent, ParamsChanged
from fleet.records import Assignment, AssignmentReply

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class AssignFailure:
    """A vehicle whose assignment failed, and why."""

    vehicle: str
    error: str


class AssignmentRpc:
    """Sends assignments over ``session`` (an open ``zenoh.Session``); ``publish`` takes the events."""

    def __init__(self, session, *, timeout_s: float, publish: Callable[[FleetEvent], None]) -> None:
        if not timeout_s > 0:
            raise ValueError(f"assignment timeout_s {timeout_s} must be > 0")
        self.session = session
        self.timeout_s = float(timeout_s)
        self.publish = publish

    def round(self, assignments: Sequence[Assignment], *, attempt: int) -> list[AssignFailure]:
        """Send every assignment at once and wait for the replies; the vehicles that failed."""
        sent = []
        for a in assignments:
            self.publish(AssignmentSent(vehicle=a.vehicle, version=a.plan_version, waypoints=len(a.waypoints_xy),
                                        attempt=attempt))
            handler = self.session.get(keys.mission(a.vehicle), payload=a.to_json(), timeout=self.timeout_s)
            sent.append((a, handler))
        failed = []
        for a, handler in sent:
            reply, error = _read_reply(handler)
            if reply is not None and reply.params_changed:
                self.publish(ParamsChanged(vehicle=a.vehicle, changes=reply.params_changed))
            if reply is not None and reply.ok and reply.plan_version == a.plan_version:
                self.publish(AssignmentHeld(vehicle=a.vehicle, version=a.plan_version, items=reply.items,
                                            upload_ms=round(reply.upload_ns / 1e6, 1),
                                            first_items=reply.first_items or reply.items))
            else:
                error = reply.error if reply is not None and reply.error else error
                self.publish(AssignmentFailed(vehicle=a.vehicle, version=a.plan_version, error=error,
                                              attempt=attempt))
                failed.append(AssignFailure(vehicle=a.vehicle, error=error))
        return failed


def _read_reply(handler) -> tuple[AssignmentReply | None, str]:
    """The bridge's reply from a query's reply handler, or None and why there is none."""
    reply = None
    error = "no reply (bridge gone?)"
    for r in handler:
        if r.ok is not None:
            try:
                reply = AssignmentReply.from_json(r.ok.payload.to_bytes())
            except RecordError as exc:
                error = str(exc)
        else:
            error = r.err.payload.to_string()
    return reply, error
