"""What the coordinator knows of each vehicle: statuses, liveliness and our own link's state as the
Zenoh threads report them, and the views of them the loop hands on (positions, the seen-so-far
mask, the progress monitor's observations, live separation's snapshots, where lost rovers stand).

The callbacks run on Zenoh threads: they record under the coordinator's lock and queue signals
(:class:`fleet.variants.Signal`, a loss :class:`fleet.variants.Cause`) for the loop; they never
plan or assign.
"""

from __future__ import annotations

from dataclasses import dataclass

from fleet.diagnose import why_not_up
from fleet.events import LinkChanged, VehicleCollided
from fleet.livesep import Snapshot
from fleet.progress import Observation
from fleet.records import Assignment, VehicleStatus
from fleet.replan import lost_rover_disc_m
from fleet.variants import GIVEN_UP, Cause, Signal


@dataclass
class VehicleState:
    """One vehicle as the coordinator holds it: its latest status, the assignment it holds."""

    status: VehicleStatus | None = None
    assignment: Assignment | None = None
    reached_upto: tuple[int, int] = (0, -1)  # (plan version, waypoint index) folded into seen


class StatusIntake:
    """The :class:`fleet.coordinator.Coordinator`'s part that takes in what the fleet reports
    (``_vehicles``, ``_alive``, ``_lock``, ``detector``, ``tracker`` are the coordinator's)."""

    def _on_status(self, st: VehicleStatus, now: int) -> None:
        v = self._vehicles.get(st.vehicle)
        if v is None:
            return
        if self.detector.is_lost(st.vehicle):
            loss = self.detector.lost.get(st.vehicle)
            if loss is not None and loss.cause in GIVEN_UP:  # heard all along: given up, or sent home
                return
            with self._lock:
                present = st.vehicle in self._alive
            if self.readmit.heard(st, now, present):
                self._signals.put((Signal.READMIT, st, now))
            return
        self.detector.status_seen(st.vehicle, now)
        with self._lock:
            before = v.status
            v.status = st
            if st.has_position:
                self._alive_changed.notify_all()
        if st.fault and (before is None or before.fault != st.fault):
            self._emit(VehicleCollided(vehicle=st.vehicle, text=st.fault, x_m=st.x_m, y_m=st.y_m,
                                       t_s=round((now - self._t0_ns) / 1e9, 3)))
            self._signals.put((Cause.COLLISION, st.vehicle, now))   # out of the survey: the others replan round it
        if st.has_position and self.tracker is not None:
            self.tracker.add(st.vehicle, st.x_m, st.y_m)
        if not st.heartbeat_fresh and st.last_heartbeat_ns:
            self._signals.put((Cause.HEARTBEAT, st.vehicle, now))
        if self.recorder is not None:
            self.recorder.status(st)

    def _on_alive(self, vehicle: str, present: bool, now: int) -> None:
        with self._lock:
            if present:
                self._alive.add(vehicle)
            else:
                self._alive.discard(vehicle)
            self._alive_changed.notify_all()
        self.detector.presence(vehicle, present, now)
        if not present:
            self._signals.put((Cause.LIVELINESS, vehicle, now))

    def _on_link(self, online: bool, now: int) -> None:
        """Our own link to the routers went or came back (a Zenoh thread): the detector at once,
        the event from the loop."""
        if online:
            self.detector.link_up(now)
        else:
            self.detector.link_down(now)
        self._signals.put((Signal.LINK, online, now))

    def _link_event(self, online: bool, now: int) -> LinkChanged:
        eff = self.link.effective
        peers = self.link.peers()
        outage = self.detector.outages[-1] if self.detector.outages else None
        back = online and outage is not None and outage.up_ns is not None
        return LinkChanged(online=online, mode=eff.mode, listening=eff.listen, routers=peers.routers,
                           peers=peers.peers, down_s=round(outage.duration_s, 3) if back else None,
                           grace_s=self.config.reconnect_grace_s if back else None,
                           t_s=round((now - self._t0_ns) / 1e9, 3))

    def _position(self, v: str) -> tuple[float, float]:
        with self._lock:
            st = self._vehicles[v].status
        return float(st.x_m), float(st.y_m)

    def _why_not_up(self, v: str, locked: bool = False) -> str:
        """Which side is silent (:func:`fleet.diagnose.why_not_up`)."""
        if not locked:
            with self._lock:
                return self._why_not_up(v, locked=True)
        return why_not_up(v, v in self._alive, self._vehicles[v].status, self.urls.get(v))

    def _fold_seen(self) -> None:
        """Add reached waypoints of the current missions, then fold positions into seen."""
        with self._lock:
            items = [(v, rec.status, rec) for v, rec in self._vehicles.items()]
        for v, st, rec in items:
            a = rec.assignment
            if st is None or a is None or st.plan_version != a.plan_version:
                continue
            version, upto = rec.reached_upto
            if version != a.plan_version:
                upto = -1
            for k in range(upto + 1, min(st.waypoint_reached, len(a.waypoints_xy) - 1) + 1):
                self.tracker.add_seen_from(*a.waypoints_xy[k])
            rec.reached_upto = (a.plan_version, max(upto, st.waypoint_reached))
        self.tracker.update()
        if self.recorder is not None:
            self.recorder.seen(self.tracker)

    def _observations(self) -> dict[str, Observation]:
        """Each alive vehicle's latest status and assignment, for the progress monitor."""
        alive = set(self.detector.alive())
        with self._lock:
            return {v: Observation(rec.status, rec.assignment, held=self.separation.is_held(v))
                    for v, rec in self._vehicles.items() if v in alive}

    def _snapshots(self) -> list[Snapshot]:
        """Every vehicle heard of, for live separation (a lost one where it was last heard)."""
        if self.tracker is None:  # not up yet
            return []
        alive = set(self.detector.alive())
        tracks = self.tracker.tracks
        with self._lock:
            return [Snapshot(v, rec.status, rec.assignment, lost=v not in alive, track=tuple(tracks.get(v, ())[-200:]))
                    for v, rec in self._vehicles.items() if rec.status is not None]

    def _lost_bodies(self) -> tuple[tuple[float, float, float], ...]:
        """Where each lost rover was last heard, as a disc a replan plans around, that the survivors'
        CENTRES keep out of (:func:`fleet.replan.lost_rover_disc_m`). A re-admitted rover is no longer
        lost, so no longer in it."""
        sep = self.config.separation
        r = lost_rover_disc_m(self.separation.radius_m, sep.separation_m, sep.lost_margin_m, self.config.vehicle_model)
        with self._lock:
            return tuple((float(rec.status.x_m), float(rec.status.y_m), r) for v, rec in sorted(self._vehicles.items())
                         if self.detector.is_lost(v) and rec.status is not None and rec.status.has_position)

    def _all_finished(self) -> bool:
        alive = self.detector.alive()
        if not alive:  # nobody left (waiting for one to come back): nobody finished
            return False
        with self._lock:
            for v in alive:
                rec = self._vehicles[v]
                st = rec.status
                if rec.assignment is None or st is None:
                    return False
                if st.plan_version != rec.assignment.plan_version or not st.mission_finished:
                    return False
        return True
