"""Assignments that failed for the coordinator's own trouble: not a loss, sent again.

An assignment round that fails while the coordinator's own Zenoh link is down, or within the
grace window after it returned (:meth:`fleet.dropout.DropoutDetector.excused`), says nothing
about the rover: the query never left the station, or its answer could not come back. Such a
failure is **deferred**, not counted: :class:`DeferredAssignments` keeps the vehicle and its
plan version, and :meth:`DeferredAssignments.due` says when to send it again: once our link
is online and the rover's bridge is heard again (its liveliness token is back), or, at the
latest, once the grace has passed (a failure then counts as usual). A deferred vehicle that
is lost meanwhile (its token not back after the grace) is dropped from the list: its work
is replanned for the others like any loss.

A bridge that already holds the plan version sent again (its answer was what got lost)
answers at once without uploading again (:mod:`fleet.bridge`), so a resend never restarts a
rover's mission.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, replace
from typing import Iterable

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class Deferral:
    """``vehicle``'s assignment of plan ``version`` failed with ``error`` at ``deferred_ns``
    (monotonic) while our own link was in trouble; ``resent`` counts the sends since."""

    vehicle: str
    version: int
    error: str
    deferred_ns: int
    resent: int = 0


class DeferredAssignments:
    """The vehicles whose assignment waits for our own link; every deferral stays in ``history``."""

    def __init__(self, *, retry_after_s: float = 0.5) -> None:
        if not retry_after_s >= 0:
            raise ValueError(f"retry_after_s {retry_after_s} must be >= 0")
        self.retry_after_ns = int(retry_after_s * 1e9)
        self._waiting: dict[str, Deferral] = {}
        self.history: list[Deferral] = []
        self._lock = threading.Lock()

    def __bool__(self) -> bool:
        return bool(self._waiting)

    @property
    def vehicles(self) -> tuple[str, ...]:
        with self._lock:
            return tuple(self._waiting)

    def defer(self, vehicle: str, version: int, error: str, now_ns: int) -> Deferral:
        """Set ``vehicle``'s failed assignment aside until it can be sent again."""
        with self._lock:
            old = self._waiting.get(vehicle)
            d = Deferral(vehicle=vehicle, version=version, error=error, deferred_ns=now_ns,
                         resent=old.resent if old is not None and old.version == version else 0)
            self._waiting[vehicle] = d
            self.history.append(d)
        log.info("%s: assignment v%d deferred (own link down or just back): %s", vehicle, version, error)
        return d

    def settled(self, vehicles: Iterable[str]) -> None:
        """These vehicles hold their assignment now (or were lost): nothing waits for them."""
        with self._lock:
            for v in vehicles:
                self._waiting.pop(v, None)

    def due(self, now_ns: int, *, online: bool, present: Iterable[str], alive: Iterable[str],
            judging: bool) -> list[str]:
        """The vehicles to send again at ``now_ns``: with our link ``online``, those whose bridge is
        ``present`` (token back), or all once ``judging`` again (the grace has passed); each at most
        every ``retry_after_s``. Vehicles no longer ``alive`` (declared lost meanwhile) are dropped."""
        alive, present = set(alive), set(present)
        with self._lock:
            for v in [v for v in self._waiting if v not in alive]:
                del self._waiting[v]
            if not online:
                return []
            out = [v for v, d in self._waiting.items()
                   if (judging or v in present) and now_ns - d.deferred_ns >= self.retry_after_ns]
            for v in out:
                self._waiting[v] = replace(self._waiting[v], resent=self._waiting[v].resent + 1)
        return out
