"""The coordinator: plan, assign, watch the fleet, replan when a rover drops out.

One thread runs the loop (:meth:`Coordinator.run`); Zenoh callbacks only
record status and queue signals. The loop:

1. waits until every vehicle's bridge is alive and reports a position;
2. plans from those positions, assigns each vehicle its part over Zenoh
   (the bridge uploads, verifies, starts and replies);
3. folds driven positions into the seen-so-far mask, checks for dropouts
   (liveliness DELETE, status silence, heartbeat lost, failed assignment:
   whichever first, once per vehicle);
4. on a dropout replans what is still unseen for the survivors from where
   they stand, warm-started from the current plan, and assigns again;
5. ends when every reachable free cell has been seen, when no vehicle is
   left, or at the time limit, with a :class:`~fleet.result.RunResult`.

The loop's helpers each have their own module: the Zenoh session (:mod:`fleet.link`), the
event bus with typed events (:mod:`fleet.bus`, :mod:`fleet.events`), the run log
(:mod:`fleet.recorder`), the assignment RPC (:mod:`fleet.assign`), the plans (:mod:`fleet.replan`),
dropouts and re-admissions (:mod:`fleet.dropout`, :mod:`fleet.readmit`), assignments deferred
for our own link (:mod:`fleet.deferred`), progress (:mod:`fleet.progress`), live separation on
its own thread (:mod:`fleet.livesep`), the operator's commands (:mod:`fleet.operator`,
:mod:`fleet.closures`) and the battery reserve (:mod:`fleet.battery`).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from fleet import keys
from fleet.assign import AssignFailure, AssignmentRpc
from fleet.bus import EventBus
from fleet.commands import HoldCommand, SkipCommand, send_command
from fleet.coordinator_config import CoordinatorConfig
from fleet.deferred import DeferredAssignments
from fleet.dropout import DropoutDetector, Loss
from fleet.diagnose import why_not_up
from fleet.errors import FleetLost
from fleet.events import FleetEvent, Finished, FleetUp, PlanMade, ReplanFailed, Replanned, VehicleLost, Waiting
from fleet.events import AssignmentDeferred, AssignmentHeld, LinkChanged, Progress, VehicleCollided, VehicleReadmitted
from fleet.link import FleetLink
from fleet.livesep import SeparationKeeper, Snapshot
from fleet.operator import OperatorDesk
from fleet.closures import AreaClosures
from fleet.battery import BatteryWatch
from fleet.readmit import GIVEN_UP, Readmission, ReadmitWatch
from fleet.progress import Observation, ProgressMonitor
from fleet.records import Assignment, VehicleStatus
from fleet.recorder import RunRecorder
from fleet.replan import (PlannerWarmUp, PlanOutcome, PlanRequest, checked_starts, given_plan, lost_rover_disc_m,
                          make_plan, routes_plan, start_allowance_m)
from fleet.result import PlanRecord, ReplanRecord, RunRecord, RunResult, summarize
from fleet.seen import SeenTracker
from mtusp.grid import reachable_from_points
from fleet.variants import Cause, Outcome, PlanReason, Signal
from fleet.zconfig import ZenohSettings

log = logging.getLogger(__name__)

WAITING_EVERY_S = 3.0  # while the fleet comes up, say every so often what is still missing
PROGRESS_EVERY_S = 5.0  # during a run, say every so often how much has been seen


@dataclass
class _Vehicle:
    status: VehicleStatus | None = None
    assignment: Assignment | None = None
    reached_upto: tuple[int, int] = (0, -1)  # (plan version, waypoint index) folded into seen


_SIGNAL_DETAIL = {Cause.LIVELINESS: "liveliness token gone", Cause.HEARTBEAT: "bridge reports heartbeat lost",
                  Cause.COLLISION: "the autopilot reports a collision or crash"}


class _NotAllUp(Exception):
    """A scenario vehicle never came up and ``allow_missing`` is off: the run ends before any start."""


class Coordinator:
    """Runs one survey with the vehicles ``vehicle_ids`` (their bridges connect to us).

    Events go out on ``bus`` (:class:`fleet.bus.EventBus`): subscribe with
    ``coordinator.bus.subscribe(callback)``, or pass ``on_event``.
    """

    def __init__(self, area, vehicle_ids, config: CoordinatorConfig, zenoh: ZenohSettings,
                 runlog=None, on_event=None, frame=None, urls: dict[str, str] | None = None) -> None:
        """``runlog``: a ``mission_io.mcaplog.RunLog`` (or None); ``frame``: the map's
        ``GeoFrame``, used only to log the map, cover and routes as WGS84 GeoJSON; ``urls``: the
        vehicles' MAVLink URLs where known (named when a vehicle does not come up)."""
        self.urls = dict(urls or {})
        self.missing: dict[str, str] = {}
        """Vehicles that never came up, and why (:mod:`fleet.diagnose`)."""
        ids = tuple(keys.check_vehicle_id(v) for v in vehicle_ids)
        if not ids or len(set(ids)) != len(ids):
            raise ValueError(f"vehicle ids {list(vehicle_ids)} must be non-empty and distinct")
        self.area = area
        self.vehicle_ids = ids
        self.config = config
        self.recorder = RunRecorder(runlog, area, frame) if runlog is not None else None
        self.link = FleetLink(zenoh, on_status=self._on_status, on_alive=self._on_alive,
                              on_mavlink=self.recorder.mavlink if self.recorder is not None else None,
                              on_link=self._on_link)
        self.bus = EventBus()
        self.bus.subscribe(self.link.publish_event)
        if self.recorder is not None:
            self.bus.subscribe(self.recorder.event)
        if on_event is not None:
            self.bus.subscribe(on_event)
        self.detector = DropoutDetector(ids, config.status_timeout_s,
                                        settle_s=config.settle_s if self.link.upstream else 0.0,
                                        grace_s=config.reconnect_grace_s)
        self.readmit = ReadmitWatch(confirm_s=config.readmit_after_s, max_per_vehicle=config.max_readmissions)
        self.readmissions: list[Readmission] = []
        self._readmitted: list[str] = []
        self._rpc: AssignmentRpc | None = None
        self._warm: PlannerWarmUp | None = None
        self.deferred = DeferredAssignments()  # assignments that failed for our own link's trouble
        self._vehicles = {v: _Vehicle() for v in ids}
        self._lock = threading.Lock()
        self._signals: queue.Queue = queue.Queue()
        self._alive: set[str] = set()
        self._alive_changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self.tracker: SeenTracker | None = None
        self.plans: list[PlanRecord] = []
        self.replans: list[ReplanRecord] = []
        self.version = 0
        self._early_losses: list[Loss] = []
        self._replan_error = ""
        self._t0_ns = time.monotonic_ns()
        self._start_ns = self._t0_ns
        self._adopted_ns = self._t0_ns  # when the newest plan was adopted
        m = config.vehicle_model
        self.progress = ProgressMonitor(config.progress, speed_m_s=m.speed_m_s, clearance_m=m.clearance_m,
                                        robot_radius_m=m.robot_radius_m, time_scale=config.time_scale,
                                        emit=self._emit, skip=self._skip,
                                        declare=lambda v, t, detail: self._declare(v, Cause.STALLED, t, detail))
        self._separation_replan = False
        self._reroutes: list[tuple] = []   # back-offs asked by live separation, for the loop
        self.first_plan = None
        """A plan document to drive first instead of planning (its vehicles those that come up); replans are
        the planner's as always."""
        self.operator = OperatorDesk(
            fleet=lambda: (self.vehicle_ids, set(self.detector.alive())), separation_held=lambda v: self.separation.is_held(v),
            send=lambda cmd: send_command(self.link.session, cmd, timeout_s=config.progress.command_timeout_s),
            signal=self._signals.put, emit=self._emit)
        self.bus.subscribe(self.operator.on_event)
        self.closures = AreaClosures(area, m.robot_radius_m + m.clearance_m)   # mtusp fleet close / open
        self.battery = BatteryWatch(config.battery)
        self._areas_changed = False
        self._battery_why: dict[str, str] = {}
        self.separation = SeparationKeeper(
            config.separation, robot_radius_m=m.robot_radius_m, speed_m_s=m.speed_m_s, time_scale=config.time_scale,
            send=self.operator.guard_resume(lambda v, action, why: send_command(
                self.link.session, HoldCommand(vehicle=v, action=action, reason=why),
                timeout_s=config.progress.command_timeout_s)),
            emit=self._emit, replan=lambda reason: setattr(self, "_separation_replan", True),
            reroute=lambda *request: self._signals.put((Signal.REROUTE, request, time.monotonic_ns())))

    def stop(self) -> None:
        """Ask the loop to end at its next step (result outcome ``stopped``)."""
        self._stop.set()

    # -- from the link (any thread) -----------------------------------------------------------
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

    def _wait_s(self, now: int) -> float:
        due = self.detector.next_due_s(now)
        return self.config.update_period_s if due is None else min(self.config.update_period_s, max(due, 0.005))

    def _emit(self, event: FleetEvent) -> None:
        self.bus.publish(event)

    # -- session ------------------------------------------------------------------------------
    def open(self) -> None:
        """Open the Zenoh session and subscribe (bridges may connect from now on)."""
        self.link.open()
        self.operator.open(self.link.session)
        if self._warm is None:  # the kernels load while the fleet comes up, not in the first plan's budget
            self._warm = PlannerWarmUp()
        if self._rpc is None:
            self._rpc = AssignmentRpc(self.link.session, timeout_s=self.config.assign_timeout_s, publish=self._emit)

    def close(self) -> None:
        self.operator.close()
        self.link.close()
        self._rpc = None

    def __enter__(self) -> "Coordinator":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the loop -------------------------------------------------------------------------------
    def run(self) -> RunResult:
        """Survey the area with the fleet; returns when done (see the module doc).

        A KeyboardInterrupt (Ctrl-C, or SIGTERM as the application maps it) after the first
        plan ends the run with outcome ``interrupted`` and the record of what happened so far.
        """
        self.open()
        self.separation.start(self._snapshots)   # live separation on its own thread
        try:
            return self._run()
        except _NotAllUp:  # no rover was started: the run ends incomplete, naming who never came up
            return self._finish(Outcome.INCOMPLETE)
        except KeyboardInterrupt:
            if self.tracker is None:
                raise
            log.warning("interrupted: ending the run with what has happened so far")
            return self._finish(Outcome.INTERRUPTED)
        finally:
            self.separation.stop()

    def _run(self) -> RunResult:
        cfg = self.config
        self._t0_ns = self.progress.t0_ns = self.separation.t0_ns = time.monotonic_ns()
        pending = self._start()
        self._start_ns = time.monotonic_ns()
        topups = 0
        next_update = 0
        next_progress = self._start_ns + int(PROGRESS_EVERY_S * 1e9)
        while True:
            pending += self._drain_signals(timeout=self._wait_s(time.monotonic_ns()) if not pending else 0.0)
            now = time.monotonic_ns()
            pending += self._check_detector(now)
            if self.deferred:
                pending += self._send_deferred(now)
            if now >= next_update or pending:
                self._fold_seen()
                observed = self._observations()
                if self.detector.judging(now):  # not while our own link is down or just back
                    pending += self.progress.check(now, observed)
                else:  # and that time does not count towards anyone's progress windows
                    self.progress.pause(now)
                alive = set(self.detector.alive())  # less any the progress check just gave up
                for v, why in self.battery.check({v: ob.status for v, ob in observed.items() if v in alive}):
                    self._battery_why[v] = why
                    self.operator.send_home(v, Cause.BATTERY, why)
                next_update = now + int(cfg.update_period_s * 1e9)
            if now >= next_progress:
                next_progress = now + int(PROGRESS_EVERY_S * 1e9)
                t = self.tracker
                self._emit(Progress(coverage=round(t.coverage, 4), seen_cells=int((t.seen & t.target).sum()),
                                    target_cells=int(t.target.sum()), active=tuple(sorted(self.detector.alive())),
                                    elapsed_s=round((now - self._start_ns) / 1e9, 1)))
            ended = self._ended(now, self._deadline_ns())
            if ended:
                return self._finish(ended)
            if pending:
                losses, pending = pending, []
                pending += self._replan(losses, PlanReason.DROPOUT)
                continue
            if self._readmitted:
                pending += self._replan([], PlanReason.READMIT)
                continue
            while self._reroutes:
                vehicle, route, reason, from_version = self._reroutes.pop(0)
                self.separation.rerouted(vehicle, self._reroute(vehicle, route, reason, from_version),
                                         time.monotonic_ns())
            if self._separation_replan:
                self._separation_replan = False
                pending += self._replan([], PlanReason.DEADLOCK)
                continue
            if self._areas_changed:  # an area closed or opened: plan on the new area, for everyone
                self._areas_changed = False
                self.area = self.closures.apply(self.operator.closed_zones(), self.tracker,
                                                [self._position(v) for v in self.detector.alive()])
                pending += self._replan([], PlanReason.AREAS)
                continue
            if self._all_finished():
                if topups >= cfg.max_topups:
                    return self._finish(Outcome.INCOMPLETE)
                topups += 1
                pending += self._replan([], PlanReason.TOPUP)

    def _deadline_ns(self) -> int:
        """When the run times out (``run_timeout_s``, or from the newest plan when that is None)."""
        cfg = self.config
        paused = self.operator.paused_ns(time.monotonic_ns())  # the clock stops while the whole fleet is paused
        if cfg.run_timeout_s is not None:
            return self._start_ns + int(cfg.run_timeout_s * 1e9) + paused
        if not self.plans:
            return self._start_ns + int(300e9)
        newest = self.plans[-1].plan
        span_s = newest.makespan_s or newest.makespan_m / cfg.vehicle_model.speed_m_s  # holds included when timed
        drive_s = span_s / cfg.time_scale
        return self._adopted_ns + int((3.0 * drive_s + 60.0) * 1e9) + paused

    def _ended(self, now: int, deadline: int) -> Outcome | str:
        """The outcome if the run is over, else "" (falsy)."""
        if self.tracker.coverage >= 1.0:
            return Outcome.COMPLETE
        if self.operator.aborted.is_set():
            return Outcome.ABORTED
        if not self.detector.alive() and not self._may_come_back(now):
            return Outcome.NO_VEHICLE_LEFT
        if self._stop.is_set():
            return Outcome.STOPPED
        if now >= deadline:
            return Outcome.TIMEOUT
        if self._replan_error:
            return Outcome.REPLAN_FAILED
        return ""

    def _start(self) -> list[Loss]:
        """Wait for the fleet, make the first plan, assign it; the losses found on the way."""
        cfg = self.config
        lease_ms = self.link.effective.lease_ms
        if lease_ms is not None and lease_ms / 1000 >= cfg.status_timeout_s:
            log.warning("zenoh lease %d ms is not shorter than status_timeout_s %.1f s: a hung router may "
                        "be taken for silent rovers", lease_ms, cfg.status_timeout_s)
        self._emit(Waiting(vehicles=self.vehicle_ids))
        present = self._wait_for_fleet()
        # where we listen and who we are connected to, once the bridges had their chance to connect
        self._emit(self._link_event(self.link.check_link() or not self.link.upstream, time.monotonic_ns()))
        missing = [v for v in self.vehicle_ids if v not in present]
        self.missing = {v: self._why_not_up(v) for v in missing}
        for v in missing:
            self._declare(v, Cause.LIVELINESS, time.monotonic_ns(), f"never came up: {self.missing[v]}", immediate=True)
        if not present:
            raise FleetLost(f"no vehicle came up within {cfg.startup_timeout_s} s: "
                            + "; ".join(f"{v}: {why}" for v, why in self.missing.items()))
        starts = checked_starts(self.area, {v: self._position(v) for v in present},
                                start_allowance_m(self.area, cfg.vehicle_model))
        self.tracker = SeenTracker(self.area, cfg.sensor_range_m, reachable_from_points(self.area, list(starts.values())))
        for v, (x, y) in starts.items():
            self.tracker.add(v, x, y)
        self.tracker.update()
        self._emit(FleetUp(vehicles=tuple(present), missing=tuple(missing)))
        if missing and not cfg.allow_missing:
            raise _NotAllUp()
        if self._warm is not None and self.first_plan is None:
            self._warm.wait()
        request = PlanRequest(vehicle_ids=tuple(present), starts_m=tuple(starts[v] for v in present),
                              params=cfg.plan_params(cfg.plan_seconds), unseen=self.tracker.unseen())
        outcome = make_plan(self.area, request) if self.first_plan is None else given_plan(self.first_plan, request)
        self._adopt(outcome, PlanReason.INITIAL)
        failed = self._assign_all()
        pending = self._take_early_losses()
        pending += [l for l in (self._declare(f.vehicle, Cause.ASSIGNMENT, time.monotonic_ns(), f.error)
                                for f in failed) if l]
        return pending

    def _wait_for_fleet(self) -> list[str]:
        t0 = time.monotonic()
        deadline = t0 + self.config.startup_timeout_s
        next_say = t0 + WAITING_EVERY_S
        while True:
            with self._lock:
                ready = [v for v in self.vehicle_ids if v in self._alive
                         and self._vehicles[v].status is not None and self._vehicles[v].status.has_position]
                why = tuple(self._why_not_up(v, locked=True) for v in self.vehicle_ids if v not in ready)
                now = time.monotonic()
                # the time our own link was down does not count against the rovers
                left = deadline + self.detector.down_s_between(int(t0 * 1e9), int(now * 1e9)) - now
                if len(ready) == len(self.vehicle_ids) or left <= 0 or self._stop.is_set():
                    return ready
                if now < next_say:
                    self._alive_changed.wait(min(left, 0.2, next_say - now))
                    continue
            next_say = now + WAITING_EVERY_S
            self._emit(Waiting(vehicles=self.vehicle_ids, missing=tuple(v for v in self.vehicle_ids if v not in ready),
                               why=why, waited_s=round(now - t0, 1), timeout_s=self.config.startup_timeout_s))

    def _why_not_up(self, v: str, locked: bool = False) -> str:
        """Which side is silent (:func:`fleet.diagnose.why_not_up`)."""
        if not locked:
            with self._lock:
                return self._why_not_up(v, locked=True)
        return why_not_up(v, v in self._alive, self._vehicles[v].status, self.urls.get(v))

    def _position(self, v: str) -> tuple[float, float]:
        with self._lock:
            st = self._vehicles[v].status
        return float(st.x_m), float(st.y_m)

    def _declare(self, v: str, cause: Cause, now_ns: int, detail: str = "", *, immediate: bool = False) -> Loss | None:
        loss = self.detector.declare(v, cause, now_ns, detail, immediate=immediate)
        if loss:
            self._emit(VehicleLost(vehicle=v, cause=cause, detail=detail,
                                   t_s=round((now_ns - self._t0_ns) / 1e9, 3)))
        return loss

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

    def _reroute(self, vehicle: str, waypoints, reason: str, from_version: int) -> int | None:
        """A one-rover replan (a broken wait cycle): ``vehicle`` drives ``waypoints`` (made from its plan
        ``from_version``) as a new plan version, the others keep theirs; the version, or None if it
        holds another plan by now or its bridge did not take it."""
        with self._lock:
            old = self._vehicles[vehicle].assignment
            if old is None or old.plan_version != from_version or self.detector.is_lost(vehicle):
                return None
            self.version += 1
            a = replace(old, plan_version=self.version, waypoints_xy=tuple(waypoints), surveillance=(), reason=reason,
                        times_s=None, holds_s=None)  # a back-off route is not timed
            routes = {v: (rec.assignment if v != vehicle else a) for v, rec in self._vehicles.items()
                      if rec.assignment is not None and v in self.detector.alive()}
        self._publish_plan(routes_plan(routes, sensor_range_m=self.plans[-1].plan.sensor_range_m, alpha=self.config.alpha,
                                       vehicle=self.config.vehicle_model, seed=self.config.seed, method="back_off"),
                           reason)
        self._emit(PlanMade(version=self.version, reason=reason, vehicles=(vehicle,), plan_s=0.0))
        if self._rpc.round([a], attempt=1):
            return None
        with self._lock:
            self._vehicles[vehicle].assignment = a
        self.separation.plan_adopted({vehicle: a.waypoints_xy}, reason)
        return self.version

    def _skip(self, vehicle: str, version: int, to_waypoint: int) -> tuple[bool, str]:
        """A stalled vehicle's recovery: its bridge makes waypoint ``to_waypoint`` the current item."""
        reply = send_command(self.link.session, SkipCommand(vehicle=vehicle, plan_version=version,
                                                            to_waypoint=to_waypoint),
                             timeout_s=self.config.progress.command_timeout_s)
        return reply.ok, reply.error

    def _all_finished(self) -> bool:
        if not self.detector.alive():  # nobody left (waiting for one to come back): nobody finished
            return False
        with self._lock:
            for v in self.detector.alive():
                rec = self._vehicles[v]
                st = rec.status
                if rec.assignment is None or st is None:
                    return False
                if st.plan_version != rec.assignment.plan_version or not st.mission_finished:
                    return False
        return True

    # -- planning and assigning -----------------------------------------------------------------
    def _adopt(self, outcome: PlanOutcome, reason: str, trigger=()) -> None:
        self.version += 1
        self._adopted_ns = time.monotonic_ns()
        plan = outcome.plan
        self.plans.append(PlanRecord(version=self.version, reason=reason, plan=plan, time_ns=time.time_ns(),
                                     plan_seconds=outcome.wall_s, trigger=tuple(trigger)))
        with self._lock:
            for veh in plan.vehicles:
                self._vehicles[veh.id].assignment = Assignment(
                    vehicle=veh.id, plan_version=self.version,
                    waypoints_xy=tuple(map(tuple, np.asarray(veh.waypoints, dtype=float))),
                    surveillance=tuple(int(i) for i in veh.surveillance), start=True, reason=reason,
                    sensor_range_m=self.config.sensor_range_m, alpha=self.config.alpha,
                    times_s=veh.times_s, holds_s=veh.holds_s, reverse=veh.reverse,
                    keep_out=tuple(self.config.keep_out.to_json()), fence=self.config.fence)
        self.separation.plan_adopted({v.id: v.waypoints for v in plan.vehicles}, reason,
                                     {v.id: (v.times_s, v.holds_s) for v in plan.vehicles})
        pj = self._publish_plan(plan, reason, outcome)
        self._emit(PlanMade(version=self.version, reason=reason, vehicles=tuple(v.id for v in plan.vehicles),
                            plan_s=round(outcome.wall_s, 3), makespan=pj.get("objective", {}).get("makespan")))

    def _publish_plan(self, plan, reason: str, outcome: PlanOutcome | None = None) -> dict:
        """Plan ``plan`` as version ``self.version``: published, logged (with the planner's ``outcome``,
        None for a plan no planner made); its JSON."""
        pj = plan.to_json()
        pj.setdefault("stats", {})["version"] = self.version
        self.link.publish_plan(version=self.version, reason=reason, plan_json=pj)
        if self.recorder is not None and outcome is not None:
            self.recorder.plan(version=self.version, reason=reason, plan_json=pj, outcome=outcome)
        elif self.recorder is not None:
            self.recorder.plan_only(version=self.version, reason=reason, plan_json=pj)
        return pj

    def _assign_all(self, only: tuple[str, ...] | None = None) -> list[AssignFailure]:
        """Send every alive vehicle (of ``only``) its assignment at once, retrying a failure once while
        the vehicle still looks alive; those that failed twice, less those deferred because our own
        link was in trouble meanwhile (:mod:`fleet.deferred`)."""
        todo = [v for v in self.detector.alive() if only is None or v in only]
        sent, t_round = tuple(todo), time.monotonic_ns()
        failed: list[AssignFailure] = []
        for attempt in (1, 2):
            with self._lock:
                assignments = [a for a in (self._vehicles[v].assignment for v in todo) if a is not None]
                positions = {v: (rec.status.x_m, rec.status.y_m) for v, rec in self._vehicles.items()
                             if rec.status is not None and rec.status.has_position}
            if attempt == 1:  # those that would drive into another at once start held (live separation)
                waits = self.separation.start_held(assignments, positions, time.monotonic_ns())
                assignments = [replace(a, start=False, held=True) if a.vehicle in waits else a for a in assignments]
            failed = self._rpc.round(assignments, attempt=attempt)
            # Apply queued liveliness/heartbeat signals now (so a dead vehicle is not retried).
            self._early_losses.extend(self._drain_signals(timeout=0.0))
            todo = [f.vehicle for f in failed if not self.detector.is_lost(f.vehicle)]
            if not todo:
                break
        failed = [f for f in failed if not self.detector.is_lost(f.vehicle)]
        self.deferred.settled(v for v in sent if v not in {f.vehicle for f in failed})
        return self._defer_excused(failed, t_round) if failed else []

    def _defer_excused(self, failed: list[AssignFailure], t_round: int) -> list[AssignFailure]:
        """Those of ``failed`` that count: none if our own link was in trouble since ``t_round``
        (behind routers, polled again after ``settle_s``, as the transports' close may come late)."""
        excused = self.detector.excused(t_round, time.monotonic_ns())
        if not excused and self.link.upstream:
            self._stop.wait(self.config.settle_s)
            self.link.check_link()
            excused = self.detector.excused(t_round, time.monotonic_ns())
        if not excused:
            return failed
        for f in failed:
            with self._lock:
                a = self._vehicles[f.vehicle].assignment
            version = a.plan_version if a is not None else self.version
            self.deferred.defer(f.vehicle, version, f.error, time.monotonic_ns())
            self._emit(AssignmentDeferred(vehicle=f.vehicle, version=version, error=f.error))
        return []

    def _send_deferred(self, now: int) -> list[Loss]:
        """Send the deferred assignments that are due again (our link is back); the losses of those
        that fail now that it is."""
        with self._lock:
            present = set(self._alive)
        due = self.deferred.due(now, online=self.detector.link_online, present=present, alive=self.detector.alive(),
                                judging=self.detector.judging(now))
        if not due:
            return []
        failed = self._assign_all(tuple(due))
        held = time.monotonic_ns()
        return self._take_early_losses() + [l for l in (self._declare(f.vehicle, Cause.ASSIGNMENT, held, f.error)
                                                        for f in failed) if l]

    def _take_early_losses(self) -> list[Loss]:
        out, self._early_losses = self._early_losses, []
        return out

    def _replan(self, losses: list[Loss], reason: str) -> list[Loss]:
        """Replan the unseen cells for the survivors; returns losses found while assigning."""
        cfg = self.config
        self._fold_seen()
        readmitted, self._readmitted = tuple(self._readmitted), []
        survivors = list(self.detector.alive())
        if not survivors or not self.tracker.unseen().any():
            return []
        readmitted = tuple(v for v in readmitted if v in survivors)
        t_start = time.monotonic_ns()
        marks = {v: len(t) for v, t in self.tracker.tracks.items()}
        detected = min((l.detected_ns for l in losses), default=t_start)
        starts = tuple(self._position(v) for v in survivors)
        try:
            outcome = make_plan(self.area, PlanRequest(
                vehicle_ids=tuple(survivors), starts_m=starts, params=cfg.plan_params(cfg.replan_seconds),
                unseen=self.tracker.unseen(), warm_start=self.plans[-1].plan,
                warm_start_version=self.plans[-1].version, blocked_m=self._lost_bodies()))
        except (ValueError, LookupError, RuntimeError) as exc:  # the rovers keep their old missions
            self._replan_error = f"{type(exc).__name__}: {exc}"
            self._emit(ReplanFailed(reason=reason, error=self._replan_error))
            return []
        trigger = tuple(l.vehicle for l in losses)
        self._adopt(outcome, reason, trigger)
        failed = self._assign_all()
        held = time.monotonic_ns()
        new_losses = self._take_early_losses()
        new_losses += [l for l in (self._declare(f.vehicle, Cause.ASSIGNMENT, held, f.error) for f in failed) if l]
        # What each survivor holds, as its bridge confirmed it: not what was sent.
        holders = {e.vehicle for e in self.bus.history
                   if isinstance(e, AssignmentHeld) and e.version == self.version}
        holding = tuple(v for v in survivors if v in holders)
        rec = ReplanRecord(version=self.version, reason=reason, lost=trigger, survivors=tuple(survivors),
                           detected_ns=detected, started_ns=t_start, held_ns=held, plan_seconds=outcome.wall_s,
                           failed=tuple(v for v in survivors if v not in holders),
                           unseen_cells=int(self.tracker.unseen().sum()), track_index=marks, held=holding,
                           readmitted=readmitted)
        self.replans.append(rec)
        for i, a in enumerate(self.readmissions):
            if a.vehicle in readmitted and a.version is None and a.vehicle in holders:
                self.readmissions[i] = replace(a, version=self.version)
        self._emit(Replanned(version=self.version, reason=reason, lost=trigger, survivors=tuple(survivors),
                             latency_s=round(rec.latency_s, 3), plan_s=round(outcome.wall_s, 3),
                             unseen_cells=rec.unseen_cells, failed=rec.failed, held=holding,
                             readmitted=readmitted))
        return new_losses

    def _record(self) -> RunRecord:
        """What happened so far, for :func:`fleet.result.summarize`."""
        with self._lock:
            statuses = {v: r.status for v, r in self._vehicles.items()}
        positions = {v: (statuses[v].x_m, statuses[v].y_m) for v in self.detector.alive()
                     if statuses.get(v) is not None and statuses[v].has_position}
        t = self.tracker
        return RunRecord(area=self.area, target=t.target, seen=t.seen.copy(), tracks=t.track_arrays(),
                         plans=tuple(self.plans), replans=tuple(self.replans),
                         losses=self.detector.losses, ignored_signals=tuple(self.detector.ignored),
                         readmissions=tuple(self.readmissions), outages=tuple(self.detector.outages),
                         suppressed_signals=tuple(self.detector.suppressed),
                         survivor_positions_m=positions, duration_s=(time.monotonic_ns() - self._start_ns) / 1e9,
                         replan_error=self._replan_error, stalls=tuple(self.progress.stalls),
                         waited_s=(self.config.reconnect_grace_s + self.config.readmit_after_s
                                   if self.readmit.may_return(self.detector.lost) else None),
                         separation=self.separation.summary(), missing=tuple(self.missing.items()),
                         allow_missing=self.config.allow_missing)

    def _finish(self, outcome: Outcome) -> RunResult:
        self.operator.finish(outcome)
        self._fold_seen()
        result = summarize(outcome, self._record())
        self._emit(Finished(outcome=outcome, coverage=round(result.coverage, 4), unseen_cells=result.unseen_cells,
                            unreachable_cells=result.unreachable_cells, message=result.message))
        return result
