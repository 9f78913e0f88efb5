"""Plans adopted and assigned: a new plan version (the first, a replan of what is unseen for the
survivors, or one rover's back-off route) published, logged and sent to the bridges in rounds,
failures retried once, deferred while our own link is in trouble (:mod:`fleet.deferred`) or
declared lost; every replan recorded (:class:`fleet.result.ReplanRecord`).
"""

from __future__ import annotations

import time
from dataclasses import replace

from fleet.assign import AssignFailure
from fleet.battery import plan_within_caps
from fleet.commands import SkipCommand, send_command
from fleet.dropout import Loss
from fleet.events import AssignmentDeferred, AssignmentHeld, PlanMade, ReplanFailed, Replanned
from fleet.records import Assignment
from fleet.replan import PlanOutcome, PlanRequest, make_plan, routes_plan
from fleet.result import PlanRecord, ReplanRecord
from fleet.variants import Cause, PlanReason
from mtusp.document import Plan, PlanStats
from mtusp.variants import Method

MAX_ASSIGN_ROUNDS = 8
"""Rounds of one assignment's queries at most, counting those that only waited again for a bridge
still uploading over a slow link (each ``assign_timeout_s``)."""


def version_stamped(plan: Plan, version: int, seed: int) -> Plan:
    """``plan`` with its fleet version in its stats (``stats.version``: the plan JSON of a run); a plan
    without stats gets the stats of a plan no planner made (``seed``)."""
    stats = plan.stats if plan.stats is not None else PlanStats(sets=0, elapsed_s=0.0, iterations=0, seed=seed)
    return replace(plan, stats=replace(stats, extra={**stats.extra, "version": version}))


class PlanAdoption:
    """The :class:`fleet.coordinator.Coordinator`'s part that adopts plans and assigns them."""

    def _adopt(self, outcome: PlanOutcome, reason: PlanReason, trigger=()) -> None:
        self.version += 1
        self._adopted_ns = time.monotonic_ns()
        plan = outcome.plan
        self.plans.append(PlanRecord(version=self.version, reason=reason, plan=plan, time_ns=time.time_ns(),
                                     plan_seconds=outcome.wall_s, trigger=tuple(trigger)))
        run = dict(keep_out=tuple(self.config.keep_out.to_json()), fence=self.config.fence)
        with self._lock:   # each vehicle's assignment is a view of the plan itself
            for veh in plan.vehicles:
                self._vehicles[veh.id].assignment = Assignment(vehicle=veh.id, plan_version=self.version,
                                                               document=plan, start=True, reason=reason, **run)
        self.separation.plan_adopted({v.id: v.waypoints for v in plan.vehicles}, reason,
                                     {v.id: (v.times_s, v.holds_s) for v in plan.vehicles})
        self._publish_plan(plan, reason, outcome)
        self._emit(PlanMade(version=self.version, reason=reason, vehicles=tuple(v.id for v in plan.vehicles),
                            plan_s=round(outcome.wall_s, 3), makespan=round(plan.makespan_m, 6)))

    def _publish_plan(self, plan: Plan, reason: str, outcome: PlanOutcome | None = None) -> None:
        """Plan ``plan`` as version ``self.version`` (stamped into its stats): published as JSON, logged as
        the typed plan (with the planner's ``outcome``, None for a plan no planner made)."""
        stamped = version_stamped(plan, self.version, self.config.seed)
        self.link.publish_plan(version=self.version, reason=reason, plan_json=stamped.to_json())
        if self.recorder is not None and outcome is not None:
            self.recorder.plan(version=self.version, reason=reason, plan=stamped, outcome=outcome)
        elif self.recorder is not None:
            self.recorder.plan_only(version=self.version, reason=reason, plan=stamped)

    def _assign_all(self, only: tuple[str, ...] | None = None) -> list[AssignFailure]:
        """Send every alive vehicle (of ``only``) its assignment at once, retrying a failure once while
        the vehicle still looks alive; those that failed twice, less those deferred because our own
        link was in trouble meanwhile (:mod:`fleet.deferred`)."""
        todo = [v for v in self.detector.alive() if only is None or v in only]
        sent, t_round = tuple(todo), time.monotonic_ns()
        failed: list[AssignFailure] = []
        tries = dict.fromkeys(todo, 0)  # failed answers per vehicle; waits for an upload under way do not count
        gave_up: dict[str, AssignFailure] = {}
        for round_no in range(MAX_ASSIGN_ROUNDS):
            with self._lock:
                assignments = [a for a in (self._vehicles[v].assignment for v in todo) if a is not None]
                positions = self._positions()
            if round_no == 0:  # those that would drive into another at once start held (live separation)
                waits = self.separation.start_held(assignments, positions, time.monotonic_ns())
                assignments = [replace(a, start=False, held=True) if a.vehicle in waits else a for a in assignments]
            failed = self._rpc.round(assignments, attempt=1 + max(tries[v] for v in todo))
            # Apply queued liveliness/heartbeat signals now (so a dead vehicle is not retried).
            self._early_losses.extend(self._drain_signals(timeout=0.0))
            failed = [f for f in failed if not self.detector.is_lost(f.vehicle)]
            working = self._handing_over(failed)
            for f in failed:
                tries[f.vehicle] += f.vehicle not in working
            gave_up.update((f.vehicle, f) for f in failed if tries[f.vehicle] >= 2)
            todo = [f.vehicle for f in failed if tries[f.vehicle] < 2]
            if not todo:
                break
        else:
            gave_up.update((f.vehicle, f) for f in failed)  # still under way after every round: failed
        failed = [f for f in gave_up.values() if not self.detector.is_lost(f.vehicle)]
        self.deferred.settled(v for v in sent if v not in {f.vehicle for f in failed})
        return self._defer_excused(failed, t_round) if failed else []

    def _handing_over(self, failed: list[AssignFailure]) -> set[str]:
        """Those of ``failed`` whose bridge says it is still handing over the assignment's mission (a
        slow or lossy link: the upload outlasts our wait); their reply is waited for again (the bridge
        answers the query sent again at once when the upload is done), not counted as a failure."""
        with self._lock:
            recs = {f.vehicle: self._vehicles[f.vehicle] for f in failed}
        return {v for v, rec in recs.items() if rec.status is not None and rec.assignment is not None
                and rec.status.assigning == rec.assignment.plan_version}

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

    def _replan(self, losses: list[Loss], reason: PlanReason) -> list[Loss]:
        """Replan the unseen cells for the survivors; returns losses found while assigning."""
        self._fold_seen()
        readmitted, self._readmitted = tuple(self._readmitted), []
        survivors = list(self.detector.alive())
        if not survivors or not self.tracker.unseen().any():
            return []
        readmitted = tuple(v for v in readmitted if v in survivors)
        t_start = time.monotonic_ns()
        marks = {v: len(t) for v, t in self.tracker.tracks.items()}
        detected = min((l.detected_ns for l in losses), default=t_start)
        try:
            outcome, over, shares = self._plan_survivors(survivors)
        except (ValueError, LookupError, RuntimeError) as exc:  # the rovers keep their old missions
            self._replan_error = f"{type(exc).__name__}: {exc}"
            self._emit(ReplanFailed(reason=reason, error=self._replan_error))
            return []
        if over:   # a share beyond a battery's reserve: that rover goes home, the signal replans for the rest
            for v, length in over.items():
                self.battery.sent.add(v)
                self._take(Loss(v, Cause.BATTERY, time.monotonic_ns(), shares[v].why(length)))
            return []
        trigger = tuple(l.vehicle for l in losses)
        self._adopt(outcome, reason, trigger)
        self.battery_caps[self.version] = {v: sh.cap_m for v, sh in shares.items()}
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

    def _positions(self) -> dict[str, tuple[float, float]]:
        """Where every vehicle with a position stands (under the lock)."""
        return {v: (rec.status.x_m, rec.status.y_m) for v, rec in self._vehicles.items()
                if rec.status is not None and rec.status.has_position}

    def _reroute(self, vehicle: str, waypoints, reason: str, from_version: int) -> int | None:
        """A one-rover replan (a broken wait cycle): ``vehicle`` drives ``waypoints`` (made from its plan
        ``from_version``) as a new plan version, the others keep theirs; the version, or None if it
        holds another plan by now or its bridge did not take it."""
        with self._lock:
            old = self._vehicles[vehicle].assignment
            if old is None or old.plan_version != from_version or self.detector.is_lost(vehicle):
                return None
            self.version += 1
            alive = set(self.detector.alive())
            routes = {v: rec.assignment for v, rec in self._vehicles.items()
                      if rec.assignment is not None and v in alive}
        routes[vehicle] = Assignment.of_route(vehicle, self.version, waypoints)   # a back-off route is not timed
        plan = routes_plan(routes, sensor_range_m=self.plans[-1].plan.sensor_range_m, alpha=self.config.alpha,
                           vehicle=self.config.vehicle_model, seed=self.config.seed, method="back_off")
        a = replace(old, plan_version=self.version, document=plan, reason=reason, start=True, held=False)
        with self._lock:
            positions = self._positions()
        if self.separation.start_held([a], positions, time.monotonic_ns()):   # its way back runs into another at once
            a = replace(a, start=False, held=True)
        self._publish_plan(plan, reason)
        self._emit(PlanMade(version=self.version, reason=reason, vehicles=(vehicle,), plan_s=0.0))
        if self._rpc.round([a], attempt=1):
            return None
        with self._lock:
            self._vehicles[vehicle].assignment = a
        self.separation.plan_adopted({vehicle: a.waypoints_xy}, reason)
        return self.version

    def _plan_survivors(self, survivors: list[str]) -> tuple[PlanOutcome, dict[str, float], dict]:
        """A replan of the unseen cells for ``survivors`` from where they stand, each rover's share within
        what its battery allows (:func:`fleet.battery.plan_within_caps`); the outcome, the rovers still
        over their caps and every rover's :class:`fleet.battery.Share`."""
        cfg = self.config
        starts = tuple(self._position(v) for v in survivors)
        base = cfg.plan_params(cfg.replan_seconds)

        def plan(heads):
            params = base if heads is None else replace(base, head_starts_m=heads)
            return make_plan(self.area, PlanRequest(
                vehicle_ids=tuple(survivors), starts_m=starts, params=params, unseen=self.tracker.unseen(),
                warm_start=self.plans[-1].plan, warm_start_version=self.plans[-1].version,
                blocked_m=self._lost_bodies()))
        shares = self.battery.shares(survivors) if base.method is Method.VIEWS else {}
        outcome, over = plan_within_caps(plan, survivors, shares) if shares else (plan(None), {})
        return outcome, over, shares

    def _skip(self, vehicle: str, version: int, to_waypoint: int) -> tuple[bool, str]:
        """A stalled vehicle's recovery: its bridge makes waypoint ``to_waypoint`` the current item."""
        reply = send_command(self.link.session, SkipCommand(vehicle=vehicle, plan_version=version,
                                                            to_waypoint=to_waypoint),
                             timeout_s=self.config.progress.command_timeout_s)
        if reply.ok:   # it drives to that waypoint now, not to the one after the last it reached
            self.separation.skipped(vehicle, version, to_waypoint)
        return reply.ok, reply.error
