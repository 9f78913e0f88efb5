"""Taking a run back after a coordinator restart (``mtusp run SCENARIO --resume RUN.mcap``).

The :class:`TakeBack` part of :class:`fleet.coordinator.Coordinator` replaces the start of a run
(:mod:`fleet.startup`) when the coordinator has a :class:`fleet.resume.ResumePoint`:

1. wait for the bridges still alive (their rovers drive on meanwhile; a bridge counts the
   coordinator gone only after its ``--on-end-grace``, :mod:`fleet.onend`);
2. fold what the first run saw back in (its logged positions and reached waypoints, by the
   coordinator's own rule, :class:`fleet.seen.SeenTracker`) and every logged plan version;
3. ask each rover's status which plan version it holds: when every rover of the newest logged plan
   still holds it, drives it (AUTO, or held by live separation) and what their remaining routes see
   covers what is unseen, the plan is adopted as it is: nothing is sent to the rovers, their
   missions are not uploaded again, nobody stops (a rover the operator had paused stays paused, one
   live separation held is let go and judged again). Otherwise (a rover lost meanwhile, one stopped or
   holding another version, a new one, or cells the remaining routes cannot see) the unseen is
   replanned for the rovers that are up (reason ``resume``), as after a dropout.

A :class:`fleet.events.Resumed` event says which it was and how long the taking back took.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from fleet.commands import HoldCommand, send_command
from fleet.dropout import Loss
from fleet.errors import FleetLost
from fleet.operator import OperatorCommand
from fleet.events import FleetUp, Resumed, Waiting
from fleet.records import Assignment, VehicleStatus
from fleet.result import PlanRecord
from fleet.seen import SeenTracker
from fleet.variants import Cause, PlanReason
from mtusp.grid import reachable_from_points

log = logging.getLogger(__name__)

TAKE_BACK_WAIT_S = 8.0
"""How long a restarted coordinator waits for the first run's rovers (their bridges reconnect within a
second or so); one not up by then is lost meanwhile and its work replanned for the others."""

_DRIVING_MODES = ("AUTO", "MISSION")   # ArduPilot's AUTO, PX4's AUTO.MISSION (as pymavlink names them)


def driving(st: VehicleStatus) -> bool:
    """The rover drives its mission (or waits held by live separation, or has finished it)."""
    return st.mission_finished or st.held or st.mode.upper() in _DRIVING_MODES


def remaining_points(route, reached: int, position: tuple[float, float], step_m: float) -> np.ndarray:
    """Points along what is left of ``route`` (its waypoints after ``reached``, from ``position``),
    at most ``step_m`` apart: where the rover's sensor will still pass."""
    return along([position] + [tuple(map(float, p)) for p in route.waypoints[max(reached, 0) + 1:]], step_m)


def along(pts, step_m: float) -> np.ndarray:
    """Points along the polyline ``pts`` at most ``step_m`` apart, its vertices included."""
    out = [np.asarray(pts[0], dtype=float)]
    for a, b in zip(pts, pts[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.asarray(out).reshape(-1, 2)


class TakeBack:
    """The coordinator's part that takes a run back from its log (``self.resume_point``)."""

    def _take_back(self) -> list[Loss]:
        """Take the fleet back (see the module doc); the losses found on the way."""
        point, t0 = self.resume_point, time.monotonic_ns()
        expected = tuple(v for v in self.vehicle_ids if v not in point.lost)
        self._emit(Waiting(vehicles=expected))
        present = self._wait_for(expected)
        self._emit(self._link_event(self.link.check_link() or not self.link.upstream, time.monotonic_ns()))
        if not present:
            wait_s = min(self.config.startup_timeout_s, TAKE_BACK_WAIT_S)
            raise FleetLost(f"no vehicle of {point.log_path} came up again within {wait_s:g} s: "
                            + "; ".join(f"{v}: {self._why_not_up(v)}" for v in expected))
        pending = [l for l in (self._declare(v, Cause.LIVELINESS, time.monotonic_ns(),
                                             "not up again after the coordinator restart" if v in expected else
                                             "lost before the coordinator restart", immediate=True)
                               for v in self.vehicle_ids if v not in present) if l]
        self._fold_logged(present)
        self._emit(FleetUp(vehicles=tuple(present), missing=tuple(v for v in self.vehicle_ids if v not in present)))
        paused = tuple(v for v in present if v in point.paused)
        if paused:   # paused by the operator before the restart: they stay so (mtusp fleet resume lets them go)
            self.operator.handle(OperatorCommand(action="pause", vehicles=paused))
        why = self._why_replan(present)
        latest = point.latest
        if not why:
            self._keep_logged(present)
        else:
            pending = self._replan(pending, PlanReason.RESUME)   # those answered: only the new ones go on
        t = self.tracker
        self._emit(Resumed(log=point.log_path, version=self.version, kept=() if why else tuple(present),
                           replan=why, seen_cells=int((t.seen & t.target).sum()), target_cells=int(t.target.sum()),
                           taken_back_s=round((time.monotonic_ns() - t0) / 1e9, 3)))
        log.info("took back the run of %s at plan v%d (%s)", point.log_path, latest.version, why or "kept")
        return pending

    def _wait_for(self, expected: tuple[str, ...]) -> list[str]:
        """The vehicles alive with a position, once every one of ``expected`` is, or its bridge says its
        autopilot is silent, or after :data:`TAKE_BACK_WAIT_S` (the others drive on meanwhile)."""
        deadline = time.monotonic() + min(self.config.startup_timeout_s, TAKE_BACK_WAIT_S)
        with self._lock:
            while True:
                ready = [v for v in self.vehicle_ids if v in self._alive and self._vehicles[v].status is not None
                         and self._vehicles[v].status.has_position]
                silent = [v for v in expected if v not in ready and self._vehicles[v].status is not None
                          and not self._vehicles[v].status.heartbeat_fresh]
                if (all(v in ready or v in silent for v in expected) or time.monotonic() >= deadline
                        or self._stop.is_set()):
                    return ready
                self._alive_changed.wait(0.2)

    def _fold_logged(self, present: list[str]) -> None:
        """The first run's plans and what it saw, then where the rovers stand now."""
        point, cfg = self.resume_point, self.config
        starts = list(point.first_starts_m) + [self._position(v) for v in present]
        self.tracker = SeenTracker(self.area, cfg.sensor_range_m, reachable_from_points(self.area, starts))
        for v, track in point.tracks_m.items():
            for x, y in track:
                self.tracker.add(v, x, y)
        for x, y in point.reached_m:
            self.tracker.add_seen_from(x, y)
        for v in present:
            self.tracker.add(v, *self._position(v))
        self.tracker.update()
        if point.seen is not None and point.seen.shape == self.tracker.seen.shape:
            self.tracker.seen |= point.seen   # what the first coordinator counted (its /seen layer)
        self.plans = [PlanRecord(version=p.version, reason=p.reason, plan=p.plan, time_ns=p.time_ns, plan_seconds=0.0)
                      for p in point.plans]
        self.version = point.latest.version
        self._log_logged()

    def _log_logged(self) -> None:
        """The second log holds the map, its grid and every plan of the first (it can be taken back in turn)."""
        if self.recorder is None:
            return
        try:
            self.recorder.map_and_grid()
        except (ValueError, RuntimeError) as exc:  # the log must never stop the survey
            log.warning("cannot log the map: %s", exc)
        for p in self.resume_point.plans:
            self.recorder.plan_only(version=p.version, reason=p.reason, plan=p.plan)

    def _why_replan(self, present: list[str]) -> str:
        """Why the newest logged plan cannot simply be kept ("" if it can)."""
        latest = self.resume_point.latest
        with self._lock:
            statuses = {v: self._vehicles[v].status for v in present}
        planned = latest.plan.vehicle_ids
        gone = [v for v in planned if v not in present]
        if gone:
            return f"{', '.join(gone)} of plan v{latest.version} not up again"
        extra = [v for v in present if v not in planned]
        if extra:
            return f"{', '.join(extra)} not in plan v{latest.version}"
        held = {v: self._held_plan(v, statuses[v].plan_version) for v in present}
        other = [f"{v} holds v{statuses[v].plan_version}" for v in present if held[v] is None]
        if other:
            return "; ".join(other)
        stopped = [f"{v} in {statuses[v].mode or 'no mode'}" for v in present if not driving(statuses[v])]
        if stopped:
            return f"not driving: {', '.join(stopped)}"
        routes = {v: held[v].plan.vehicle_plan(v) for v in present}
        self._fold_driven(routes, statuses)
        left = self._unseen_beyond_routes(routes, statuses)
        return f"{left} unseen cells off the rovers' remaining routes" if left else ""

    def _held_plan(self, vehicle: str, version: int):
        """The logged plan whose mission ``vehicle`` holds (its bridge's ``plan_version``), unless a later
        plan gave it another route (a back-off route of another rover copies the others' routes as they
        are); None if superseded or not logged."""
        plans = self.resume_point.plans
        held = next((p for p in plans if p.version == version), None)
        if held is None or vehicle not in held.plan.vehicle_ids:
            return None
        route = held.plan.vehicle_plan(vehicle).waypoints
        for p in plans:
            if p.version > version and (vehicle not in p.plan.vehicle_ids
                                        or not np.array_equal(p.plan.vehicle_plan(vehicle).waypoints, route)):
                return None
        return held

    def _fold_driven(self, routes: dict, statuses: dict[str, VehicleStatus]) -> None:
        """What each rover saw while no coordinator logged it: its route up to the waypoint it reports
        having reached now, then to where it stands (it drives the plan it holds)."""
        step = 0.5 * float(self.area.resolution)
        for v, st in statuses.items():
            route = routes[v]
            done = [tuple(map(float, p)) for p in route.waypoints[: max(st.waypoint_reached, 0) + 1]]
            for x, y in along(done + [(st.x_m, st.y_m)], step):
                self.tracker.add_seen_from(x, y)
        self.tracker.update()

    def _unseen_beyond_routes(self, routes: dict, statuses: dict[str, VehicleStatus]) -> int:
        """Unseen target cells that no rover's remaining route passes within sight of."""
        from mtusp.visibility import seen_mask

        unseen = self.tracker.unseen()
        if not unseen.any():
            return 0
        step = 0.5 * float(self.area.resolution)
        pts = [remaining_points(routes[v], st.waypoint_reached, (st.x_m, st.y_m), step)
               for v, st in statuses.items()]
        seen = seen_mask(self.area, np.concatenate(pts), self.config.sensor_range_m, targets=unseen)
        return int((unseen & ~seen).sum())

    def _keep_logged(self, present: list[str]) -> None:
        """Adopt the logged plans as the rovers hold them (each its own version, the newest for most):
        nothing goes to them but a release of those the first coordinator held for live separation
        (the new one decides again)."""
        latest, cfg = self.resume_point.latest, self.config
        run = dict(keep_out=tuple(cfg.keep_out.to_json()), fence=cfg.fence)
        with self._lock:
            plans = {v: self._held_plan(v, self._vehicles[v].status.plan_version) for v in present}
            for v, p in plans.items():
                self._vehicles[v].assignment = Assignment(vehicle=v, plan_version=p.version, document=p.plan,
                                                          start=True, reason=p.reason, **run)
            held = [v for v in present if self._vehicles[v].status.held and not self.operator.is_paused(v)]
        self._adopted_ns = time.monotonic_ns()
        routes = {v: p.plan.vehicle_plan(v) for v, p in plans.items()}
        self.separation.plan_adopted({v: r.waypoints for v, r in routes.items()}, latest.reason,
                                     {v: (r.times_s, r.holds_s) for v, r in routes.items()})
        self.link.publish_plan(version=latest.version, reason=latest.reason, plan_json=latest.plan.to_json())
        for v in held:
            reply = send_command(self.link.session, HoldCommand(vehicle=v, action="resume", reason="coordinator restart"),
                                 timeout_s=cfg.progress.command_timeout_s)
            if not reply.ok:
                log.warning("%s: not released after the restart: %s", v, reply.error)


def bridges_heard(session, vehicle_ids, timeout_s: float = 3.0) -> set[str]:
    """Which of ``vehicle_ids`` have a bridge publishing its status on ``session`` (waiting at most
    ``timeout_s`` for all): after a restart, the bridges of the first run that still serve their
    rovers (``mtusp run --resume`` starts no second bridge on a rover's link)."""
    import threading

    from fleet import keys

    wanted, heard, done = set(vehicle_ids), set(), threading.Event()
    lock = threading.Lock()

    def on_status(sample) -> None:
        vehicle = str(sample.key_expr).rsplit("/", 2)[-2]
        with lock:
            if vehicle in wanted:
                heard.add(vehicle)
                if heard == wanted:
                    done.set()
    sub = session.declare_subscriber(keys.ALL_STATUS, on_status)
    try:
        done.wait(timeout_s)
    finally:
        sub.undeclare()
    with lock:
        return set(heard)
