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

The :class:`Coordinator` is this module's loop and wiring with one part per concern, each a
module of its own: what the fleet reports (:mod:`fleet.intake`), losses and the loop's signals
(:mod:`fleet.losses`), the start of a run (:mod:`fleet.startup`) or its taking back after a restart
(:mod:`fleet.takeback`) and the plans adopted and
assigned (:mod:`fleet.adoption`). Their helpers each have their own module too: the Zenoh session
(:mod:`fleet.link`), the event bus with typed events (:mod:`fleet.bus`, :mod:`fleet.events`), the
run log (:mod:`fleet.recorder`), the assignment RPC (:mod:`fleet.assign`), the plans
(:mod:`fleet.replan`), dropouts and re-admissions (:mod:`fleet.dropout`, :mod:`fleet.readmit`),
assignments deferred for our own link (:mod:`fleet.deferred`), progress (:mod:`fleet.progress`),
live separation on its own thread (:mod:`fleet.livesep`), the operator's commands
(:mod:`fleet.operator`, :mod:`fleet.closures`) and the battery reserve (:mod:`fleet.battery`).
"""

from __future__ import annotations

import logging
import queue
import threading
import time

from fleet import keys
from fleet.adoption import PlanAdoption
from fleet.assign import AssignmentRpc
from fleet.battery import BatteryWatch
from fleet.bus import EventBus
from fleet.closures import AreaClosures
from fleet.commands import HoldCommand, send_command
from fleet.coordinator_config import CoordinatorConfig
from fleet.deferred import DeferredAssignments
from fleet.detectors import FailureDetector
from fleet.dropout import DropoutDetector, Loss
from fleet.events import FleetEvent, Finished, Progress
from fleet.intake import StatusIntake, VehicleState
from fleet.link import FleetLink
from fleet.livesep import SeparationKeeper
from fleet.losses import LossHandling
from fleet.operator import OperatorDesk
from fleet.progress import ProgressMonitor
from fleet.readmit import Readmission, ReadmitWatch
from fleet.recorder import RunRecorder
from fleet.replan import PlannerWarmUp
from fleet.result import PlanRecord, ReplanRecord, RunRecord, RunResult, summarize
from fleet.seen import SeenTracker
from fleet.startup import NotAllUp, StartUp
from fleet.takeback import TakeBack
from fleet.variants import Cause, Outcome, PlanReason, Signal
from fleet.zconfig import ZenohSettings

__all__ = ["Coordinator", "CoordinatorConfig"]

log = logging.getLogger(__name__)

PROGRESS_EVERY_S = 5.0  # during a run, say every so often how much has been seen


class Coordinator(StatusIntake, LossHandling, StartUp, TakeBack, PlanAdoption):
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
        self.recorder = RunRecorder(runlog, area, frame)
        """The log (when ``runlog``) and the live layers (``recorder.layers``: add a live view's sink)."""
        self.link = FleetLink(zenoh, on_status=self._on_status, on_alive=self._on_alive,
                              on_mavlink=self.recorder.mavlink if runlog is not None else None,
                              on_link=self._on_link)
        self.bus = EventBus()
        self.bus.subscribe(self.link.publish_event)
        if self.recorder is not None:
            self.bus.subscribe(self.recorder.event)
        if on_event is not None:
            self.bus.subscribe(on_event)
        self._rpc: AssignmentRpc | None = None
        self._warm: PlannerWarmUp | None = None
        self._vehicles = {v: VehicleState() for v in ids}
        self._lock = threading.Lock()
        self._signals: queue.Queue = queue.Queue()
        self._alive: set[str] = set()
        self._alive_changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self.tracker: SeenTracker | None = None
        self.plans: list[PlanRecord] = []
        self.replans: list[ReplanRecord] = []
        self.version = 0
        self._replan_error = ""
        self._t0_ns = time.monotonic_ns()
        self._start_ns = self._t0_ns
        self._adopted_ns = self._t0_ns  # when the newest plan was adopted
        self.first_plan = None
        """A plan document to drive first instead of planning (its vehicles those that come up); replans are
        the planner's as always."""
        self.resume_point = None
        """A :class:`fleet.resume.ResumePoint`: the run is taken back from its log instead of started
        (:mod:`fleet.takeback`)."""
        self._watch_losses(ids, config)
        self._serve_operator(area, config)

    def _watch_losses(self, ids: tuple[str, ...], config: CoordinatorConfig) -> None:
        """The watchers that declare losses: dropouts, re-admissions, deferrals, progress."""
        self.detector = DropoutDetector(ids, config.status_timeout_s,
                                        settle_s=config.settle_s if self.link.upstream else 0.0,
                                        grace_s=config.reconnect_grace_s)
        self.readmit = ReadmitWatch(confirm_s=config.readmit_after_s, max_per_vehicle=config.max_readmissions)
        self.readmissions: list[Readmission] = []
        self._readmitted: list[str] = []
        self.deferred = DeferredAssignments()  # assignments that failed for our own link's trouble
        self._early_losses: list[Loss] = []
        m = config.vehicle_model
        self.progress = ProgressMonitor(config.progress, speed_m_s=m.speed_m_s, clearance_m=m.clearance_m,
                                        robot_radius_m=m.robot_radius_m, time_scale=config.time_scale,
                                        emit=self._emit, skip=self._skip)
        self.battery = BatteryWatch(config.battery)
        self.battery_caps: dict[int, dict[str, float]] = {}
        """Per replanned version, each rover's cap on its route from its battery (:mod:`fleet.battery`)."""
        self.detectors: tuple[FailureDetector, ...] = (self.progress, self.battery)
        """Judged at each update, in this order (:meth:`_monitor`); the dropout detector at every pass."""
        self._why: dict[tuple[Cause, str], str] = {}   # (cause, vehicle) -> why, of a rover sent home

    def _serve_operator(self, area, config: CoordinatorConfig) -> None:
        """The operator's desk, area closures, the battery reserve and live separation."""
        m = config.vehicle_model
        self._separation_replan = False
        self._reroutes: list[tuple] = []   # back-offs asked by live separation, for the loop
        self.operator = OperatorDesk(
            fleet=lambda: (self.vehicle_ids, set(self.detector.alive())), separation_held=lambda v: self.separation.is_held(v),
            send=lambda cmd: send_command(self.link.session, cmd, timeout_s=config.progress.command_timeout_s),
            signal=self._signals.put, emit=self._emit)
        self.bus.subscribe(self.operator.on_event)
        self.closures = AreaClosures(area, m.robot_radius_m + m.clearance_m)   # mtusp fleet close / open
        self._areas_changed = False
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
        except NotAllUp:  # no rover was started: the run ends incomplete, naming who never came up
            return self._finish(Outcome.INCOMPLETE)
        except KeyboardInterrupt:
            if self.tracker is None:
                raise
            log.warning("interrupted: ending the run with what has happened so far")
            return self._finish(Outcome.INTERRUPTED)
        finally:
            self.separation.stop()

    def _run(self) -> RunResult:
        self._t0_ns = self.progress.t0_ns = self.separation.t0_ns = time.monotonic_ns()
        pending = self._start() if self.resume_point is None else self._take_back()
        self._start_ns = time.monotonic_ns()
        self._topups = 0
        next_update = 0
        next_progress = self._start_ns + int(PROGRESS_EVERY_S * 1e9)
        while True:
            pending += self._drain_signals(timeout=self._wait_s(time.monotonic_ns()) if not pending else 0.0)
            now = time.monotonic_ns()
            pending += self._check_detector(now)
            if self.deferred:
                pending += self._send_deferred(now)
            if now >= next_update or pending:
                pending += self._monitor(now)
                next_update = now + int(self.config.update_period_s * 1e9)
            if now >= next_progress:
                next_progress = now + int(PROGRESS_EVERY_S * 1e9)
                self._say_progress(now)
            ended = self._ended(now, self._deadline_ns())
            if ended:
                return self._finish(ended)
            pending, ended = self._act(pending)
            if ended:
                return self._finish(ended)

    def _wait_s(self, now: int) -> float:
        due = self.detector.next_due_s(now)
        return self.config.update_period_s if due is None else min(self.config.update_period_s, max(due, 0.005))

    def _monitor(self, now: int) -> list[Loss]:
        """The periodic update: seen-so-far, then the :attr:`detectors` (progress, the battery reserve); the losses."""
        self._fold_seen()
        return self._judge(self.detectors, now, self._observations())

    def _say_progress(self, now: int) -> None:
        t = self.tracker
        self._emit(Progress(coverage=round(t.coverage, 4), seen_cells=int((t.seen & t.target).sum()),
                            target_cells=int(t.target.sum()), active=tuple(sorted(self.detector.alive())),
                            elapsed_s=round((now - self._start_ns) / 1e9, 1)))

    def _act(self, pending: list[Loss]) -> tuple[list[Loss], Outcome | str]:
        """The loop's one decision after an update: replan for the losses ``pending``, a re-admission,
        a wait cycle or a changed area, carry out back-offs, or top up when every mission is done;
        the losses found meanwhile and the outcome if the run ends ("" if not)."""
        if pending:
            return self._replan(pending, PlanReason.DROPOUT), ""
        if self._readmitted:
            return self._replan([], PlanReason.READMIT), ""
        while self._reroutes:
            vehicle, route, reason, from_version = self._reroutes.pop(0)
            self.separation.rerouted(vehicle, self._reroute(vehicle, route, reason, from_version),
                                     time.monotonic_ns())
        if self._separation_replan:
            self._separation_replan = False
            return self._replan([], PlanReason.DEADLOCK), ""
        if self._areas_changed:  # an area closed or opened: plan on the new area, for everyone
            self._areas_changed = False
            self.area = self.closures.apply(self.operator.closed_zones(), self.tracker,
                                            [self._position(v) for v in self.detector.alive()])
            return self._replan([], PlanReason.AREAS), ""
        if self._all_finished():
            if self._topups >= self.config.max_topups:
                return [], Outcome.INCOMPLETE
            self._topups += 1
            return self._replan([], PlanReason.TOPUP), ""
        return [], ""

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
        self.recorder.seen(self.tracker, force=True)
        result = summarize(outcome, self._record())
        self._emit(Finished(outcome=outcome, coverage=round(result.coverage, 4), unseen_cells=result.unseen_cells,
                            unreachable_cells=result.unreachable_cells, message=result.message))
        return result
