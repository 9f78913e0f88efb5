"""Losses and the loop's signals: what the Zenoh threads queued, turned into declared losses
(once per vehicle, :class:`fleet.dropout.DropoutDetector`), re-admissions of lost rovers heard
again (:mod:`fleet.readmit`), and whether a lost rover may still come back.
"""

from __future__ import annotations

import queue
import time

from fleet.detectors import FleetView
from fleet.dropout import Loss
from fleet.events import VehicleLost, VehicleReadmitted
from fleet.readmit import Readmission
from fleet.records import VehicleStatus
from fleet.variants import Cause, Signal


class LossHandling:
    """The :class:`fleet.coordinator.Coordinator`'s part that declares losses and takes rovers back
    (``detector``, ``readmit``, ``_signals``, ``_why`` are the coordinator's)."""

    def _declare(self, v: str, cause: Cause, now_ns: int, detail: str = "", *, immediate: bool = False) -> Loss | None:
        loss = self.detector.declare(v, cause, now_ns, detail, immediate=immediate)
        if loss:
            self._emit(VehicleLost(vehicle=v, cause=cause, detail=detail,
                                   t_s=round((now_ns - self._t0_ns) / 1e9, 3)))
        return loss

    def _check_detector(self, now: int) -> list[Loss]:
        """The losses the dropout detector finds due now (silence, settled DELETEs, end of a grace), declared.

        Behind routers, our own link is polled first: a router that goes takes every bridge's
        token with it, and on a loaded machine its transport event can reach us after the settle
        time of those DELETEs. Polled here, the outage is known before anyone is judged."""
        self.link.check_link()  # does nothing for a session that is the hub (always online)
        return self._judge((self.detector,), now, {})

    def _judge(self, detectors, now: int, observed: dict) -> list[Loss]:
        """What each of ``detectors`` (:class:`fleet.detectors.FailureDetector`) finds at ``now`` in the
        ``observed`` rovers not lost by then (a rover one of them gave up is not judged by the next), taken."""
        judging = self.detector.judging(now)  # not while our own link is down or just back
        out = []
        for detector in detectors:
            view = FleetView({v: ob for v, ob in observed.items() if not self.detector.is_lost(v)}, judging)
            out += [loss for found in detector.find(now, view) if (loss := self._take(found))]
        return out

    def _take(self, found: Loss) -> Loss | None:
        """A detector's finding: a rover of a ``sends_home`` cause goes home (RTL) and is declared by the
        signal that follows; any other is declared now (None: it already was lost)."""
        if found.cause.sends_home:
            self._why[(found.cause, found.vehicle)] = found.detail
            self.operator.send_home(found.vehicle, found.cause, found.detail)
            return None
        return self._declare(found.vehicle, found.cause, found.detected_ns, found.detail, immediate=True)

    def _drain_signals(self, timeout: float) -> list[Loss]:
        out = []
        try:
            item = self._signals.get(timeout=timeout) if timeout > 0 else self._signals.get_nowait()
        except queue.Empty:
            return out
        while True:
            cause, v, t = item
            if cause == Signal.LINK:
                self._emit(self._link_event(v, t))
                loss = None
            elif cause == Signal.READMIT:
                self._readmit_vehicle(v, t)
                loss = None
            elif cause == Signal.ABORT:
                loss = None
            elif cause == Signal.AREAS:
                self._areas_changed, loss = True, None
            elif cause == Signal.REROUTE:  # a back-off of live separation: the loop carries it out between its steps
                self._reroutes.append(v)
                loss = None
            else:   # a loss cause: its own words, or those of the finding that sent the rover home
                cause = Cause(cause)
                loss = self._declare(v, cause, t, self._why.pop((cause, v), cause.detail), immediate=cause.given_up)
            if loss:
                out.append(loss)
            try:
                item = self._signals.get_nowait()
            except queue.Empty:
                return out

    def _take_early_losses(self) -> list[Loss]:
        out, self._early_losses = self._early_losses, []
        return out

    def _readmit_vehicle(self, st: VehicleStatus, now: int) -> None:
        """Take the lost vehicle of ``st`` back from where it stands; the loop replans for it."""
        v = st.vehicle
        loss = self.detector.readmit(v, now)
        self.readmit.readmitted(v)
        if loss is None:
            return
        with self._lock:
            self._vehicles[v].status = st
        if self.tracker is not None:
            self.tracker.add(v, st.x_m, st.y_m)
        rec = Readmission(vehicle=v, lost_cause=loss.cause, lost_ns=loss.detected_ns, heard_ns=now,
                          readmitted_ns=time.monotonic_ns(), x_m=float(st.x_m), y_m=float(st.y_m))
        self.readmissions.append(rec)
        self._readmitted.append(v)
        self._emit(VehicleReadmitted(vehicle=v, lost_cause=loss.cause, away_s=round(rec.away_s, 3),
                                     x_m=rec.x_m, y_m=rec.y_m, t_s=round((now - self._t0_ns) / 1e9, 3)))

    def _may_come_back(self, now: int) -> bool:
        """Whether a lost rover could still come back (every rover gone at once may be a break of
        the network, ours or beyond our router): while our own link is down, and for
        ``reconnect_grace_s`` (plus the re-admission's confirmation) after the last loss or the
        link's return, whichever is later, the run waits for one to be heard again."""
        if self._stop.is_set() or not self.readmit.may_return(self.detector.lost):
            return False
        return not self.detector.link_online or now < self._give_up_ns()

    def _give_up_ns(self) -> int:
        """Until when lost rovers are waited for (see :meth:`_may_come_back`)."""
        last = max([l.detected_ns for l in self.detector.losses] + [self.detector.back_since_ns() or 0])
        return last + int((self.config.reconnect_grace_s + self.config.readmit_after_s) * 1e9)
