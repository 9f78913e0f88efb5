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
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass

import numpy as np

from fleet import keys
from fleet.dropout import DropoutDetector, Loss
from fleet.errors import FleetLost, RecordError
from fleet.records import Assignment, AssignmentReply, FleetEvent, VehicleStatus
from fleet import reproduce
from fleet.replan import PlanRequest, make_plan, snap_start
from fleet.result import PlanRecord, ReplanRecord, RunResult, summarize
from fleet.seen import SeenTracker, reachable_mask
from fleet.zconfig import ZenohSettings, open_session

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CoordinatorConfig:
    """Tuning of the loop; times in seconds."""

    sensor_range_m: float
    alpha: float = 1.0
    finish: str = "free"
    plan_seconds: float = 3.0
    replan_seconds: float = 0.5
    seed: int = 1
    status_timeout_s: float = 1.5
    assign_timeout_s: float = 15.0
    startup_timeout_s: float = 30.0
    run_timeout_s: float = 300.0
    update_period_s: float = 0.2
    max_topups: int = 2

    def __post_init__(self) -> None:
        for name in ("sensor_range_m", "plan_seconds", "replan_seconds", "status_timeout_s",
                     "assign_timeout_s", "startup_timeout_s", "run_timeout_s", "update_period_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}={getattr(self, name)} must be > 0")


@dataclass
class _Vehicle:
    status: VehicleStatus | None = None
    assignment: Assignment | None = None
    reached_upto: tuple[int, int] = (0, -1)  # (plan version, waypoint index) folded into seen


class Coordinator:
    """Runs one survey with the vehicles ``vehicle_ids`` (their bridges connect to us)."""

    def __init__(self, area, vehicle_ids, config: CoordinatorConfig, zenoh: ZenohSettings,
                 runlog=None, on_event=None, frame=None) -> None:
        """``runlog``: a ``mission_io.mcaplog.RunLog`` (or None); ``frame``: the map's
        ``GeoFrame``, used only to log the map, cover and routes as WGS84 GeoJSON."""
        ids = tuple(keys.check_vehicle_id(v) for v in vehicle_ids)
        if not ids or len(set(ids)) != len(ids):
            raise ValueError(f"vehicle ids {list(vehicle_ids)} must be non-empty and distinct")
        self.area = area
        self.vehicle_ids = ids
        self.config = config
        self.zenoh = zenoh
        self.runlog = runlog
        self.frame = frame
        self.on_event = on_event
        self.detector = DropoutDetector(ids, config.status_timeout_s)
        self._vehicles = {v: _Vehicle() for v in ids}
        self._lock = threading.Lock()
        self._signals: queue.Queue = queue.Queue()
        self._alive: set[str] = set()
        self._alive_changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self.tracker: SeenTracker | None = None
        self.plans: list[PlanRecord] = []
        self.replans: list[ReplanRecord] = []
        self.events: list[FleetEvent] = []
        self.version = 0
        self._session = None
        self._early_losses: list[Loss] = []
        self._replan_error = ""
        self._subs: list = []
        self._t0_ns = time.monotonic_ns()

    def stop(self) -> None:
        """Ask the loop to end at its next step (result outcome ``stopped``)."""
        self._stop.set()

    # -- Zenoh callbacks (any thread) -------------------------------------------------------
    def _on_status(self, sample) -> None:
        now = time.monotonic_ns()
        try:
            st = VehicleStatus.from_json(sample.payload.to_bytes())
        except RecordError as exc:
            log.warning("bad status on %s: %s", sample.key_expr, exc)
            return
        v = self._vehicles.get(st.vehicle)
        if v is None or self.detector.is_lost(st.vehicle):
            return
        self.detector.status_seen(st.vehicle, now)
        with self._lock:
            v.status = st
            if st.has_position:
                self._alive_changed.notify_all()
        if st.has_position and self.tracker is not None:
            self.tracker.add(st.vehicle, st.x_m, st.y_m)
        if not st.heartbeat_fresh and st.last_heartbeat_ns:
            self._signals.put(("heartbeat", st.vehicle, now))
        if self.runlog is not None:
            self.runlog.status(st.vehicle, st.to_dict())
            if st.latitude_deg is not None:
                self.runlog.fix(st.vehicle, st.latitude_deg, st.longitude_deg, st.altitude_m or 0.0)

    def _on_alive(self, sample) -> None:
        import zenoh

        now = time.monotonic_ns()
        try:
            vehicle = keys.vehicle_of(str(sample.key_expr))
        except ValueError:
            return
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(vehicle)
            else:
                self._alive.discard(vehicle)
            self._alive_changed.notify_all()
        if sample.kind != zenoh.SampleKind.PUT:
            self._signals.put(("liveliness", vehicle, now))

    def _on_mavlink(self, sample) -> None:
        from fleet.bridge import unpack_mavlink

        try:
            vehicle = keys.vehicle_of(str(sample.key_expr))
            direction, t_ns, raw = unpack_mavlink(sample.payload.to_bytes())
        except (ValueError, RecordError):
            return
        self.runlog.mavlink(vehicle, direction, raw, t_ns)

    # -- events ------------------------------------------------------------------------------
    def _emit(self, kind: str, **fields) -> None:
        ev = FleetEvent(kind, time.time_ns(), fields)
        self.events.append(ev)
        log.info("event %s %s", kind, fields)
        if self._session is not None:
            try:
                self._session.put(keys.EVENTS, ev.to_json())
            except Exception as exc:
                log.debug("event publish failed: %s", exc)
        if self.runlog is not None:
            self.runlog.event(kind, **fields)
        if self.on_event is not None:
            self.on_event(ev)

    # -- the loop ------------------------------------------------------------------------------
    def open(self) -> None:
        """Open the Zenoh session and subscribe (bridges may connect from now on)."""
        if self._session is not None:
            return
        self._session = open_session(self.zenoh)
        s = self._session
        self._subs = [s.declare_subscriber(keys.ALL_STATUS, self._on_status),
                      s.liveliness().declare_subscriber(keys.ALL_ALIVE, self._on_alive, history=True)]
        if self.runlog is not None:
            self._subs.append(s.declare_subscriber(keys.ALL_MAVLINK, self._on_mavlink))

    def close(self) -> None:
        if self._session is None:
            return
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._session.close()
        self._session = None

    def __enter__(self) -> "Coordinator":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def run(self) -> RunResult:
        """Survey the area with the fleet; returns when done (see the module doc)."""
        self.open()
        return self._run()

    def _run(self) -> RunResult:
        cfg = self.config
        self._t0_ns = time.monotonic_ns()
        self._emit("waiting", vehicles=list(self.vehicle_ids))
        present = self._wait_for_fleet()
        missing = [v for v in self.vehicle_ids if v not in present]
        for v in missing:
            self._declare(v, "liveliness", time.monotonic_ns(), "never came up")
        if not present:
            raise FleetLost(f"no vehicle came up within {cfg.startup_timeout_s} s "
                            f"(waited for {', '.join(self.vehicle_ids)})")
        starts = {v: snap_start(self.area, *self._position(v)) for v in present}
        target = reachable_mask(self.area, list(starts.values()))
        self.tracker = SeenTracker(self.area, cfg.sensor_range_m, target)
        for v, (x, y) in starts.items():
            self.tracker.add(v, x, y)
        self.tracker.update()
        self._emit("fleet_up", vehicles=present, missing=missing)

        t_plan = time.monotonic_ns()
        outcome = make_plan(self.area, PlanRequest(
            tuple(present), tuple(starts[v] for v in present), cfg.sensor_range_m, cfg.alpha,
            cfg.plan_seconds, cfg.seed, cfg.finish, unseen=self.tracker.unseen()))
        self._adopt(outcome, "initial", t_plan)
        failed = self._assign_all(start=True)
        pending: list[Loss] = self._take_early_losses()
        pending += [l for l in (self._declare(v, "assignment", time.monotonic_ns(), e)
                                for v, e in failed) if l]
        self.start_ns = time.monotonic_ns()
        topups = 0
        deadline = self.start_ns + int(cfg.run_timeout_s * 1e9)
        next_update = 0
        while True:
            pending += self._drain_signals(timeout=cfg.update_period_s if not pending else 0.0)
            now = time.monotonic_ns()
            pending += self.detector.check_silence(now)
            if now >= next_update or pending:
                self._fold_seen()
                next_update = now + int(cfg.update_period_s * 1e9)
            if self.tracker.coverage >= 1.0:
                return self._finish("complete")
            if not self.detector.alive():
                return self._finish("no_vehicle_left")
            if self._stop.is_set():
                return self._finish("stopped")
            if now >= deadline:
                return self._finish("timeout")
            if self._replan_error:
                return self._finish("replan_failed")
            if pending:
                losses, pending = pending, []
                pending += self._replan(losses, "dropout")
                continue
            if self._all_finished():
                if topups >= cfg.max_topups:
                    return self._finish("incomplete")
                topups += 1
                pending += self._replan([], "topup")

    def _wait_for_fleet(self) -> list[str]:
        deadline = time.monotonic() + self.config.startup_timeout_s
        with self._lock:
            while True:
                ready = [v for v in self.vehicle_ids if v in self._alive
                         and self._vehicles[v].status is not None and self._vehicles[v].status.has_position]
                left = deadline - time.monotonic()
                if len(ready) == len(self.vehicle_ids) or left <= 0 or self._stop.is_set():
                    return ready
                self._alive_changed.wait(min(left, 0.2))

    def _position(self, v: str) -> tuple[float, float]:
        with self._lock:
            st = self._vehicles[v].status
        return float(st.x_m), float(st.y_m)

    def _declare(self, v: str, cause: str, now_ns: int, detail: str = "") -> Loss | None:
        loss = self.detector.declare(v, cause, now_ns, detail)
        if loss:
            self._emit("lost", vehicle=v, cause=cause, detail=detail,
                       t_s=round((now_ns - self._t0_ns) / 1e9, 3))
        return loss

    def _drain_signals(self, timeout: float) -> list[Loss]:
        out = []
        try:
            item = self._signals.get(timeout=timeout) if timeout > 0 else self._signals.get_nowait()
        except queue.Empty:
            return out
        while True:
            cause, v, t = item
            detail = {"liveliness": "liveliness token gone", "heartbeat": "bridge reports heartbeat lost"}[cause]
            loss = self._declare(v, cause, t, detail)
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

    def _all_finished(self) -> bool:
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
    def _adopt(self, outcome, reason: str, t_start_ns: int, trigger=()) -> None:
        self.version += 1
        plan = outcome.plan
        pj = plan.to_json()
        pj.setdefault("stats", {})["version"] = self.version
        rec = PlanRecord(self.version, reason, plan, time.time_ns(), outcome.seconds, tuple(trigger))
        self.plans.append(rec)
        with self._lock:
            for veh in plan.vehicles:
                self._vehicles[veh.id].assignment = Assignment(
                    veh.id, self.version, tuple(map(tuple, np.asarray(veh.waypoints, dtype=float))),
                    tuple(int(i) for i in veh.surveillance), True, reason,
                    self.config.sensor_range_m, self.config.alpha)
        if self._session is not None:
            import json

            self._session.put(keys.PLAN, json.dumps({"version": self.version, "reason": reason,
                                                     "plan": pj}))
        if self.runlog is not None:
            try:
                if self.version == 1 and self.frame is not None:
                    self.runlog.map(self.area, outcome.cover, self.frame)
                if self.version == 1:
                    self.runlog.json(reproduce.GRID_TOPIC, reproduce.GRID_SCHEMA, reproduce.grid_record(self.area))
                if outcome.used is not None and outcome.request is not None:
                    req = outcome.request
                    self.runlog.json(reproduce.REQUEST_TOPIC, reproduce.REQUEST_SCHEMA, reproduce.request_record(
                        self.version, reason, req, outcome.used, outcome.iterations, req.warm_start_version))
                self.runlog.plan(pj, self.version, reason, frame=self.frame)
            except (ValueError, RuntimeError) as exc:  # the log must never stop the survey
                log.warning("cannot log plan v%d: %s", self.version, exc)
        self._emit("plan", version=self.version, reason=reason, vehicles=[v.id for v in plan.vehicles],
                   plan_s=round(outcome.seconds, 3), makespan=pj.get("objective", {}).get("makespan"))

    def _assign_all(self, start: bool) -> list[tuple[str, str]]:
        """Send every alive vehicle its assignment at once, retrying a failure once while the
        vehicle still looks alive; (vehicle, error) of those that failed twice."""
        todo = list(self.detector.alive())
        failed: list[tuple[str, str]] = []
        for attempt in (1, 2):
            failed = self._assign_round(todo, start, attempt)
            self._drain_into_pending()
            todo = [v for v, _ in failed if not self.detector.is_lost(v)]
            if not todo:
                break
        return [(v, e) for v, e in failed if not self.detector.is_lost(v)]

    def _drain_into_pending(self) -> None:
        """Apply queued liveliness/heartbeat signals now (so a dead vehicle is not retried)."""
        self._early_losses.extend(self._drain_signals(timeout=0.0))

    def _assign_round(self, vehicles, start: bool, attempt: int) -> list[tuple[str, str]]:
        sent = []
        for v in vehicles:
            with self._lock:
                a = self._vehicles[v].assignment
            if a is None:
                continue
            self._emit("assign", vehicle=v, version=a.plan_version, waypoints=len(a.waypoints_xy),
                       attempt=attempt)
            handler = self._session.get(keys.mission(v), payload=a.to_json(),
                                        timeout=self.config.assign_timeout_s)
            sent.append((v, a, handler))
        failed = []
        for v, a, handler in sent:
            reply = None
            error = "no reply (bridge gone?)"
            for r in handler:
                if r.ok is not None:
                    try:
                        reply = AssignmentReply.from_json(r.ok.payload.to_bytes())
                    except RecordError as exc:
                        error = str(exc)
                else:
                    error = r.err.payload.to_string()
            if reply is not None and reply.ok and reply.plan_version == a.plan_version:
                self._emit("assigned", vehicle=v, version=a.plan_version, items=reply.items,
                           upload_ms=round(reply.upload_ns / 1e6, 1))
            else:
                error = reply.error if reply is not None and reply.error else error
                self._emit("assign_failed", vehicle=v, version=a.plan_version, error=error, attempt=attempt)
                failed.append((v, error))
        return failed

    def _take_early_losses(self) -> list[Loss]:
        out, self._early_losses = self._early_losses, []
        return out

    def _replan(self, losses: list[Loss], reason: str) -> list[Loss]:
        """Replan the unseen cells for the survivors; returns losses found while assigning."""
        cfg = self.config
        self._fold_seen()
        survivors = list(self.detector.alive())
        if not survivors or not self.tracker.unseen().any():
            return []
        t_start = time.monotonic_ns()
        marks = {v: len(t) for v, t in self.tracker.tracks.items()}
        detected = min((l.detected_ns for l in losses), default=t_start)
        starts = tuple(self._position(v) for v in survivors)
        try:
            outcome = make_plan(self.area, PlanRequest(
                tuple(survivors), starts, cfg.sensor_range_m, cfg.alpha, cfg.replan_seconds, cfg.seed,
                cfg.finish, unseen=self.tracker.unseen(), warm_start=self.plans[-1].plan,
                warm_start_version=self.plans[-1].version))
        except (ValueError, LookupError, RuntimeError) as exc:  # the rovers keep their old missions
            self._replan_error = f"{type(exc).__name__}: {exc}"
            self._emit("replan_failed", reason=reason, error=self._replan_error)
            return []
        trigger = [l.vehicle for l in losses]
        self._adopt(outcome, reason, t_start, trigger)
        failed = self._assign_all(start=True)
        held = time.monotonic_ns()
        new_losses = self._take_early_losses()
        new_losses += [l for l in (self._declare(v, "assignment", held, e) for v, e in failed) if l]
        rec = ReplanRecord(self.version, reason, tuple(trigger), tuple(survivors), detected, t_start,
                           held, outcome.seconds, tuple(v for v, _ in failed),
                           int(self.tracker.unseen().sum()), marks)
        self.replans.append(rec)
        self._emit("replanned", version=self.version, reason=reason, lost=trigger, survivors=survivors,
                   latency_s=round(rec.latency_s, 3), plan_s=round(outcome.seconds, 3),
                   unseen_cells=rec.unseen_cells, failed=list(rec.failed))
        return new_losses

    def _finish(self, outcome: str) -> RunResult:
        self._fold_seen()
        with self._lock:
            statuses = {v: r.status for v, r in self._vehicles.items()}
        result = summarize(outcome, self, statuses)
        self._emit("finished", outcome=outcome, coverage=round(result.coverage, 4),
                   unseen_cells=result.unseen_cells, unreachable_cells=result.unreachable_cells,
                   message=result.message)
        return result
