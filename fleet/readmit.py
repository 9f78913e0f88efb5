"""Taking a lost rover back: a link loss is not a death.

A rover declared lost whose bridge is heard again (its liveliness token is back and its
statuses report a fresh autopilot heartbeat and a position, steadily for ``confirm_s``) is
re-admitted: the coordinator takes it back into the run from where it stands and replans
what is still unseen for every vehicle, the re-admitted one included (its old work was
already given to the others when it was lost). :class:`ReadmitWatch` decides when a lost
rover counts as back; each rover is re-admitted at most ``max_per_vehicle`` times (a flapping
link does not replan for ever).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from fleet.variants import GIVEN_UP, Cause


@dataclass(frozen=True, kw_only=True)
class Readmission:
    """A lost vehicle taken back: when it was lost (and why), when it was heard again and
    re-admitted (monotonic ns), where it stood (map frame, metres), the replan that gave it
    work (None until one did)."""

    vehicle: str
    lost_cause: Cause
    lost_ns: int
    heard_ns: int
    readmitted_ns: int
    x_m: float
    y_m: float
    version: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "lost_cause", Cause(self.lost_cause))

    @property
    def away_s(self) -> float:
        return (self.readmitted_ns - self.lost_ns) / 1e9


class ReadmitWatch:
    """Watches the statuses of lost vehicles; :meth:`heard` says when one is back."""

    def __init__(self, *, confirm_s: float = 1.0, max_per_vehicle: int = 3) -> None:
        if not confirm_s >= 0:
            raise ValueError(f"readmit confirm_s {confirm_s} must be >= 0")
        if not max_per_vehicle >= 0:
            raise ValueError(f"readmit max_per_vehicle {max_per_vehicle} must be >= 0")
        self.confirm_ns = int(confirm_s * 1e9)
        self.max_per_vehicle = int(max_per_vehicle)
        self._since: dict[str, int] = {}
        self._count: dict[str, int] = {}
        self._signalled: set[str] = set()
        self._lock = threading.Lock()

    def heard(self, status, now_ns: int, token_present: bool) -> bool:
        """A status of a lost vehicle arrived; True once, when it has been back for ``confirm_s``."""
        v = status.vehicle
        # a rover that reports a collision or crash stays out until it is armed again (fault cleared)
        good = bool(token_present and status.heartbeat_fresh and status.has_position and not status.fault)
        with self._lock:
            if v in self._signalled or self._count.get(v, 0) >= self.max_per_vehicle:
                return False
            if not good:
                self._since.pop(v, None)
                return False
            since = self._since.setdefault(v, now_ns)
            if now_ns - since < self.confirm_ns:
                return False
            self._signalled.add(v)
            return True

    def readmitted(self, vehicle: str) -> None:
        """``vehicle`` was taken back: count it; it may be watched again once lost again."""
        with self._lock:
            self._count[vehicle] = self._count.get(vehicle, 0) + 1
            self._signalled.discard(vehicle)
            self._since.pop(vehicle, None)

    def may_return(self, lost) -> tuple[str, ...]:
        """Of ``lost`` (vehicle -> ``fleet.dropout.Loss``), those that may still be taken back: not
        given up as stalled (heard all along) or sent home by the operator, with re-admissions left."""
        with self._lock:
            return tuple(v for v, loss in lost.items()
                         if loss.cause not in GIVEN_UP and self._count.get(v, 0) < self.max_per_vehicle)

    def count(self, vehicle: str) -> int:
        with self._lock:
            return self._count.get(vehicle, 0)
