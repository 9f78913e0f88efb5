"""Dropout detection: decide, once, that a vehicle is lost.

Three signals, whichever comes first:

- ``liveliness``: the bridge's liveliness token went away (process killed:
  at once; process hung: when the Zenoh lease runs out);
- ``silence``: no status record for longer than ``status_timeout_s``;
- ``heartbeat``: the bridge reports that the autopilot's heartbeat is stale.

Idempotent: a vehicle is declared lost at most once; a repeated or late
signal returns None. Time is passed in (monotonic ns), so the logic is tested
without sleeping.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Loss:
    """A vehicle declared lost: by which signal, when (monotonic ns) and why."""

    vehicle: str
    cause: str  # "liveliness" | "silence" | "heartbeat" | "assignment"
    detected_ns: int
    detail: str = ""


class DropoutDetector:
    """Tracks the vehicles of a run and declares each lost at most once."""

    CAUSES = ("liveliness", "silence", "heartbeat", "assignment")

    def __init__(self, vehicles, status_timeout_s: float = 1.5) -> None:
        if not status_timeout_s > 0:
            raise ValueError(f"status_timeout_s {status_timeout_s} must be > 0")
        self.status_timeout_ns = int(status_timeout_s * 1e9)
        self._last_status_ns: dict[str, int | None] = {v: None for v in vehicles}
        self._lost: dict[str, Loss] = {}
        self.ignored: list[tuple[str, str]] = []  # (vehicle, cause) of repeated/late signals
        self._lock = threading.RLock()

    @property
    def vehicles(self) -> tuple[str, ...]:
        return tuple(self._last_status_ns)

    @property
    def lost(self) -> dict[str, Loss]:
        return dict(self._lost)

    def alive(self) -> tuple[str, ...]:
        return tuple(v for v in self._last_status_ns if v not in self._lost)

    def is_lost(self, vehicle: str) -> bool:
        return vehicle in self._lost

    def status_seen(self, vehicle: str, now_ns: int) -> None:
        """A status record from ``vehicle`` arrived at ``now_ns``."""
        with self._lock:
            if vehicle in self._last_status_ns and vehicle not in self._lost:
                self._last_status_ns[vehicle] = now_ns

    def declare(self, vehicle: str, cause: str, now_ns: int, detail: str = "") -> Loss | None:
        """Declare ``vehicle`` lost by ``cause``; None if unknown or already lost."""
        if cause not in self.CAUSES:
            raise ValueError(f"dropout cause {cause!r} is not one of {self.CAUSES}")
        with self._lock:
            if vehicle not in self._last_status_ns:
                log.debug("ignoring %s signal for unknown vehicle %s", cause, vehicle)
                return None
            if vehicle in self._lost:
                self.ignored.append((vehicle, cause))
                log.info("%s already lost (%s); late %s signal ignored",
                         vehicle, self._lost[vehicle].cause, cause)
                return None
            loss = Loss(vehicle, cause, now_ns, detail)
            self._lost[vehicle] = loss
        log.info("%s lost: %s %s", vehicle, cause, detail)
        return loss

    def check_silence(self, now_ns: int) -> list[Loss]:
        """Declare lost every vehicle whose status has been silent too long.

        A vehicle that never sent a status is not judged here (the start-up
        wait has its own timeout).
        """
        found = []
        with self._lock:
            last = list(self._last_status_ns.items())
        for v, t in last:
            if v in self._lost or t is None:
                continue
            if now_ns - t > self.status_timeout_ns:
                loss = self.declare(v, "silence", now_ns,
                                    f"no status for {(now_ns - t) / 1e9:.2f} s")
                if loss:
                    found.append(loss)
        return found
