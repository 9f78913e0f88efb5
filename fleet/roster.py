"""Who the coordinator has heard and whom it has declared lost: the answer to ``mtusp/roster``.

A viewer that joins a run late (``mtusp status --once``) would otherwise see only the rovers
publishing now: a lost rover's bridge is gone, its liveliness token with it. The coordinator's
link keeps, per vehicle, the last status it received and, once the coordinator declares the
vehicle lost (a :class:`fleet.events.VehicleLost` it publishes), when and why; a
:class:`fleet.events.VehicleReadmitted` clears that. The JSON answer::

    {"vehicles": {"ugv2": {"status": {...VehicleStatus...} | null,
                           "lost": {"since_ns": T, "cause": "liveliness", "detail": "..."} | null}}}

``since_ns`` is the coordinator's wall clock (``time.time_ns()``).
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass

from fleet.events import FleetEvent, VehicleLost, VehicleReadmitted
from fleet.records import VehicleStatus


@dataclass(frozen=True)
class LostMark:
    """When (wall clock ns) and why the coordinator declared a vehicle lost."""

    since_ns: int
    cause: str
    detail: str = ""

    def to_dict(self) -> dict:
        return {"since_ns": self.since_ns, "cause": self.cause, "detail": self.detail}

    @classmethod
    def from_dict(cls, data) -> "LostMark | None":
        if not isinstance(data, dict) or not isinstance(data.get("since_ns"), int):
            return None
        return cls(int(data["since_ns"]), str(data.get("cause", "")), str(data.get("detail", "")))


class Roster:
    """The last status and the lost mark of every vehicle heard; safe from any thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._status: dict[str, VehicleStatus] = {}
        self._lost: dict[str, LostMark] = {}

    def on_status(self, status: VehicleStatus) -> None:
        with self._lock:
            self._status[status.vehicle] = status

    def on_event(self, event: FleetEvent) -> None:
        with self._lock:
            if isinstance(event, VehicleLost):
                self._lost[event.vehicle] = LostMark(event.time_ns, event.cause, event.detail)
            elif isinstance(event, VehicleReadmitted):
                self._lost.pop(event.vehicle, None)

    def lost(self) -> dict[str, LostMark]:
        with self._lock:
            return dict(self._lost)

    def to_json(self) -> bytes:
        with self._lock:
            names = sorted(set(self._status) | set(self._lost))
            out = {v: {"status": self._status[v].to_dict() if v in self._status else None,
                       "lost": self._lost[v].to_dict() if v in self._lost else None} for v in names}
        return json.dumps({"vehicles": out}, separators=(",", ":")).encode()
