"""Dropout detection: decide, once, that a vehicle is lost; and tell it from a blip of our own link.

Signals, whichever is observed first names the cause:

- ``heartbeat``: the bridge reports that the autopilot's heartbeat is stale (the autopilot
  went first and the bridge was alive to say so; the bridge reports it in a status before it
  drops its token);
- ``liveliness``: the bridge's liveliness token went away (bridge killed: at once; bridge
  hung or its link cut: when the Zenoh lease runs out);
- ``silence``: no status record for longer than ``status_timeout_s``;
- ``assignment``: an assignment failed twice.

Idempotent: a vehicle is declared lost at most once while it stays lost; a repeated or late
signal returns None and is kept in ``ignored``. A lost vehicle heard again can be re-admitted
(:meth:`DropoutDetector.readmit`); every loss stays in ``losses``.

The coordinator's own link (:mod:`fleet.connectivity`): while it is down (:meth:`link_down`)
nobody is judged; after it returns (:meth:`link_up`) every vehicle has ``grace_s`` to show up
again before the usual rules apply; a vehicle whose token is not back by then is lost by
``liveliness``, one whose status is not back by then by ``silence``. Signals set aside this
way are kept in ``suppressed``. :meth:`DropoutDetector.excused` answers the same question for a
failure observed over a span of time (an assignment round; :mod:`fleet.deferred`). Because a router's close and the tokens' DELETEs arrive in
either order, a liveliness DELETE is judged ``settle_s`` after it was observed (0 for a
coordinator that is the hub: it has no link of its own to lose).

Time is passed in (monotonic ns), so the logic is tested without sleeping.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

from fleet.variants import NETWORK_CAUSES, Cause

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Loss:
    """A vehicle declared lost: by which signal, when (monotonic ns) and why."""

    vehicle: str
    cause: Cause
    detected_ns: int
    detail: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "cause", Cause(self.cause))


@dataclass(frozen=True, kw_only=True)
class Outage:
    """The coordinator's own link was down from ``down_ns`` to ``up_ns`` (None: still down)."""

    down_ns: int
    up_ns: int | None = None

    @property
    def duration_s(self) -> float | None:
        return None if self.up_ns is None else (self.up_ns - self.down_ns) / 1e9


class DropoutDetector:
    """Tracks the vehicles of a run and declares each lost at most once (while lost)."""

    CAUSES = tuple(Cause)

    def __init__(self, vehicles, status_timeout_s: float = 1.5, *, settle_s: float = 0.0,
                 grace_s: float = 5.0) -> None:
        if not status_timeout_s > 0:
            raise ValueError(f"status_timeout_s {status_timeout_s} must be > 0")
        if not settle_s >= 0:
            raise ValueError(f"settle_s {settle_s} must be >= 0")
        if not grace_s >= 0:
            raise ValueError(f"grace_s {grace_s} must be >= 0")
        self.status_timeout_ns = int(status_timeout_s * 1e9)
        self.settle_ns = int(settle_s * 1e9)
        self.grace_ns = int(grace_s * 1e9)
        self._last_status_ns: dict[str, int | None] = {v: None for v in vehicles}
        self._present: dict[str, bool | None] = {v: None for v in vehicles}
        self._lost: dict[str, Loss] = {}
        self._history: list[Loss] = []
        self._deferred: dict[str, tuple[int, str]] = {}  # vehicle -> (observed ns, detail) of a DELETE
        self.ignored: list[tuple[str, str]] = []  # (vehicle, cause) of repeated/late signals
        self.suppressed: list[tuple[str, str]] = []  # (vehicle, cause) set aside: our own link was down
        self.outages: list[Outage] = []
        self._down_since: int | None = None
        self._grace_until: int | None = None
        self._grace_pending = False
        self._lock = threading.RLock()

    @property
    def vehicles(self) -> tuple[str, ...]:
        return tuple(self._last_status_ns)

    @property
    def lost(self) -> dict[str, Loss]:
        """The vehicles lost now (a re-admitted one is no longer here)."""
        return dict(self._lost)

    @property
    def losses(self) -> tuple[Loss, ...]:
        """Every loss of the run, in order (re-admitted vehicles' included)."""
        return tuple(self._history)

    def alive(self) -> tuple[str, ...]:
        return tuple(v for v in self._last_status_ns if v not in self._lost)

    def is_lost(self, vehicle: str) -> bool:
        return vehicle in self._lost

    @property
    def link_online(self) -> bool:
        return self._down_since is None

    def judging(self, now_ns: int) -> bool:
        """False while our own link is down or within the grace window after it returned: nobody's
        progress or presence is judged then."""
        with self._lock:
            return self._down_since is None and (self._grace_until is None or now_ns >= self._grace_until)

    def status_seen(self, vehicle: str, now_ns: int) -> None:
        """A status record from ``vehicle`` arrived at ``now_ns``."""
        with self._lock:
            if vehicle in self._last_status_ns and vehicle not in self._lost:
                self._last_status_ns[vehicle] = now_ns

    def presence(self, vehicle: str, present: bool, now_ns: int) -> None:
        """``vehicle``'s liveliness token appeared (True) or went (False) at ``now_ns``."""
        with self._lock:
            if vehicle not in self._present:
                return
            self._present[vehicle] = present
            if present:
                self._deferred.pop(vehicle, None)  # back within the settle window: a flap

    # -- our own link -------------------------------------------------------------------------
    def link_down(self, now_ns: int) -> None:
        """The coordinator's session lost its routers: judge nobody until :meth:`link_up`."""
        with self._lock:
            if self._down_since is None:
                self._down_since = now_ns
                self.outages.append(Outage(down_ns=now_ns))
        log.warning("own zenoh link down: no vehicle is judged until it returns")

    def link_up(self, now_ns: int) -> None:
        """The link is back: every vehicle gets ``grace_s`` to show up again."""
        with self._lock:
            if self._down_since is None:
                return
            self.outages[-1] = Outage(down_ns=self._down_since, up_ns=now_ns)
            self._down_since = None
            self._grace_until = now_ns + self.grace_ns
            self._grace_pending = True
            restart = self._grace_until - self.status_timeout_ns
            for v, t in self._last_status_ns.items():
                if t is not None and t < restart:
                    self._last_status_ns[v] = restart
        log.warning("own zenoh link back after %.2f s: %.1f s grace for the vehicles to reappear",
                    self.outages[-1].duration_s, self.grace_ns / 1e9)

    def excused(self, start_ns: int, end_ns: int) -> bool:
        """Whether our own link was in trouble at any time from ``start_ns`` to ``end_ns`` (down,
        within ``settle_s`` before it went, or within the grace after it returned): a failure
        observed over that span (an assignment, a command) may be our link's doing, not the rover's."""
        with self._lock:
            if self._down_since is not None:
                return True
            return any(o.down_ns - self.settle_ns <= end_ns and start_ns <= (o.up_ns or end_ns) + self.grace_ns
                       for o in self.outages)

    def down_s_between(self, start_ns: int, end_ns: int) -> float:
        """Seconds our own link was down from ``start_ns`` to ``end_ns`` (both monotonic)."""
        with self._lock:
            spans = [(o.down_ns, o.up_ns if o.up_ns is not None else end_ns) for o in self.outages]
        return sum(max(0, min(b, end_ns) - max(a, start_ns)) for a, b in spans) / 1e9

    def back_since_ns(self) -> int | None:
        """When our link last returned (None: it never went)."""
        with self._lock:
            ups = [o.up_ns for o in self.outages if o.up_ns is not None]
        return max(ups) if ups else None

    def _blacked_out(self, t_ns: int) -> bool:
        """Whether a network signal observed at ``t_ns`` may be our own link's doing."""
        if self._down_since is not None:
            return True
        if self._grace_until is not None and t_ns < self._grace_until:
            return True
        return any(o.down_ns - self.settle_ns <= t_ns <= (o.up_ns or t_ns) for o in self.outages)

    # -- signals --------------------------------------------------------------------------------
    def declare(self, vehicle: str, cause: Cause | str, now_ns: int, detail: str = "", *,
                immediate: bool = False) -> Loss | None:
        """Declare ``vehicle`` lost by ``cause``; None if unknown, already lost, set aside
        (our own link was down) or deferred (a liveliness DELETE with ``settle_s`` > 0, judged by
        :meth:`check`; ``immediate`` declares it now)."""
        cause = Cause(cause)   # an unknown one: RecordError (a ValueError) naming the causes
        with self._lock:
            if vehicle not in self._last_status_ns:
                log.debug("ignoring %s signal for unknown vehicle %s", cause, vehicle)
                return None
            if vehicle in self._lost:
                self.ignored.append((vehicle, cause))
                log.info("%s already lost (%s); late %s signal ignored",
                         vehicle, self._lost[vehicle].cause, cause)
                return None
            if cause in NETWORK_CAUSES and self._blacked_out(now_ns):
                self.suppressed.append((vehicle, cause))
                log.info("%s: %s signal set aside (own link down or just back)", vehicle, cause)
                return None
            if cause == Cause.LIVELINESS and self.settle_ns > 0 and not immediate:
                self._deferred.setdefault(vehicle, (now_ns, detail))
                return None
            return self._record(vehicle, cause, now_ns, detail)

    def _record(self, vehicle: str, cause: Cause, now_ns: int, detail: str) -> Loss:
        loss = Loss(vehicle, cause, now_ns, detail)
        self._lost[vehicle] = loss
        self._history.append(loss)
        self._deferred.pop(vehicle, None)
        log.info("%s lost: %s %s", vehicle, cause, detail)
        return loss

    def next_due_s(self, now_ns: int) -> float | None:
        """Seconds until a deferred signal or the grace window falls due (None: nothing waits)."""
        with self._lock:
            due = [t + self.settle_ns for t, _ in self._deferred.values()]
            if self._grace_pending and self._grace_until is not None:
                due.append(self._grace_until)
        return max(0.0, (min(due) - now_ns) / 1e9) if due else None

    def check(self, now_ns: int) -> list[Loss]:
        """The losses falling due at ``now_ns`` (:meth:`find`), declared."""
        with self._lock:
            return [self._record(f.vehicle, f.cause, f.detected_ns, f.detail) for f in self._due(now_ns)]

    def find(self, now_ns: int, fleet=None) -> list[Loss]:
        """Losses falling due at ``now_ns``, not yet declared (:class:`fleet.detectors.FailureDetector`;
        ``fleet`` is not needed): settled liveliness DELETEs, tokens not back at the end of a grace
        window, and statuses silent too long. The coordinator declares each (:meth:`declare`, with
        ``immediate``); a settled DELETE is no longer waited for once found.

        A vehicle that never sent a status is not judged by silence (the start-up wait has its
        own timeout)."""
        with self._lock:
            return self._due(now_ns)

    def _due(self, now_ns: int) -> list[Loss]:
        found: dict[str, Loss] = {}
        if self._down_since is not None:
            return []
        for v, (t, detail) in list(self._deferred.items()):
            if now_ns - t < self.settle_ns:
                continue
            del self._deferred[v]
            if v in self._lost:
                continue
            if self._blacked_out(t):
                self.suppressed.append((v, Cause.LIVELINESS))
                continue
            found[v] = Loss(v, Cause.LIVELINESS, t, detail)
        if self._grace_pending and self._grace_until is not None and now_ns >= self._grace_until:
            self._grace_pending = False
            for v, present in self._present.items():
                if present is False and v not in self._lost and v not in found:
                    found[v] = Loss(v, Cause.LIVELINESS, now_ns,
                                    f"token not back {self.grace_ns / 1e9:.1f} s after our link returned")
        for v, t in list(self._last_status_ns.items()):
            if v in self._lost or v in found or t is None:
                continue
            if now_ns - t > self.status_timeout_ns:
                if self._grace_until is not None and now_ns < self._grace_until:
                    continue
                found[v] = Loss(v, Cause.SILENCE, now_ns, f"no status for {(now_ns - t) / 1e9:.2f} s")
        return list(found.values())

    check_silence = check  # the name the coordinator's loop used first

    # -- coming back --------------------------------------------------------------------------
    def readmit(self, vehicle: str, now_ns: int) -> Loss | None:
        """Take a lost ``vehicle`` back (it is heard again); its loss, or None if it was not lost."""
        with self._lock:
            loss = self._lost.pop(vehicle, None)
            if loss is None:
                return None
            self._last_status_ns[vehicle] = now_ns
            self._present[vehicle] = True
            self._deferred.pop(vehicle, None)
        log.info("%s re-admitted (lost by %s)", vehicle, loss.cause)
        return loss
