"""Losses and the loop's signals: what the Zenoh threads queued, turned into declared losses
(once per vehicle, :class:`fleet.dropout.DropoutDetector`), re-admissions of lost rovers heard
again (:mod:`fleet.readmit`), and whether a lost rover may still come back.
"""

from __future__ import annotations

import queue
import time

from fleet.dropout import Loss
from fleet.events import VehicleLost, VehicleReadmitted
from fleet.readmit import Readmission
from fleet.records import VehicleStatus
from fleet.variants import Cause, Signal

_SIGNAL_DETAIL = {Cause.LIVELINESS: "liveliness token gone", Cause.HEARTBEAT: "bridge reports heartbeat lost",
                  Cause.COLLISION: "the autopilot reports a collision or crash"}


class LossHandling:
    """The :class:`fleet.coordinator.Coordinator`'s part that declares losses and takes rovers back
    (``detector``, ``readmit``, ``_signals`` are the coordinator's)."""

    def _declare(self, v: str, cause: Cause, now_ns: int, detail: str = "", *, immediate: bool = False) -> Loss | None:
        loss = self.detector.declare(v, cause, now_ns, detail, immediate=immediate)
        if loss:
            self._emit(VehicleLost(vehicle=v, cause=cause, detail=detail,
                                   t_s=round((now_ns - self._t0_ns) / 1e9, 3)))
        return loss

    def _check_detector(self, now: int) -> list[Loss]:
        """The losses the detector finds due now (silence, settled DELETEs, end of a grace), announced.

        Behind routers, our own link is polled first: a router that goes takes every bridge's
        token with it, and on a loaded machine its transport event can reach us after the settle
        time of those DELETEs. Polled here, the outage is known before anyone is judged."""
        self.link.check_link()  # does nothing for a session that is the hub (always online)
        found = self.detector.check(now)
        for loss in found:
            self._emit(VehicleLost(vehicle=loss.vehicle, cause=loss.cause, detail=loss.detail,
                                   t_s=round((loss.detected_ns - self._t0_ns) / 1e9, 3)))
        return found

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
            elif cause == Cause.BATTERY:
                loss = self._declare(v, Cause.BATTERY, t, self._battery_why.pop(v, "battery reserve reached"),
                                     immediate=True)
            elif cause == Cause.HOME:
                loss = self._declare(v, Cause.HOME, t, "sent home (RTL) by the operator", immediate=True)
            elif cause == Signal.REROUTE:  # a back-off of live separation: the loop carries it out between its steps
                self._reroutes.append(v)
                loss = None
            else:
                loss = self._declare(v, cause, t, _SIGNAL_DETAIL[cause])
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
