"""Live separation in the coordinator: hold a rover that would come too close, let it go, break
wait cycles. The decisions are :mod:`fleet.separation`'s; this module keeps the state between
the loop's calls, sends the commands (:class:`fleet.commands.HoldCommand` through the bridge)
and publishes the events (``hold``, ``release``, ``deadlock_broken``).

The keeper runs on a thread of its own (:meth:`SeparationKeeper.start`): every ``period_s`` it
takes a :class:`Snapshot` per vehicle from the coordinator and checks them
(:meth:`~SeparationKeeper.check`), so it goes on while the coordinator's loop plans or waits for
uploads (the rovers drive on meanwhile). The coordinator tells it of every plan it adopts
(:meth:`SeparationKeeper.plan_adopted`: the priorities follow the plan's routes) and asks it which
rovers start held (:meth:`~SeparationKeeper.start_held`). A wait cycle of movers is broken by a
back-off route for the lower-ranked one, handed to the coordinator's ``reroute(vehicle,
waypoints, reason, from_version)``, which its loop carries out (a one-rover replan: a new plan
version for that rover, assigned as any other) and answers with
:meth:`~SeparationKeeper.rerouted`; a wait for a body that will never move (a lost rover) asks
the coordinator for a replan (``replan(reason)``), in which the lost rover is an obstacle.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Callable

from fleet.events import DeadlockBroken, FleetEvent, VehicleHeld, VehicleReleased
from fleet.commands import HoldAction
from fleet.variants import DeadlockAction, PlanReason
from fleet.sepstate import BackOffStop, CommandLag, Hold, KeeperState, SeparationSummary, Snapshot
from fleet.separation import (Body, Decision, SeparationConfig, advanced, back_off_way, decide, leg_speeds_m_s,
                              polyline_gap_m, priority_key, route_length_m, trajectory, times, wait_cycles,
                              whole_route_clear)

log = logging.getLogger(__name__)

RETRY_S = 1.0  # a hold or resume that failed is sent again after this long (wall)


class SeparationKeeper:
    """See the module doc. ``send(vehicle, action, reason) -> CommandReply``; ``emit(event)``;
    ``reroute(vehicle, waypoints, reason, from_version)`` (answered by :meth:`rerouted`); ``replan(reason)``."""

    def __init__(self, config: SeparationConfig, *, robot_radius_m: float, speed_m_s: float, time_scale: float,
                 send: Callable, emit: Callable[[FleetEvent], None], reroute: Callable, replan: Callable,
                 t0_ns: int = 0) -> None:
        self.config = config
        self.radius_m = config.radius_m(robot_radius_m)
        self.speed_m_s = float(speed_m_s)
        self.time_scale = float(time_scale)
        self.send, self.emit, self.reroute, self.replan = send, emit, reroute, replan
        self.t0_ns = t0_ns
        self._s = KeeperState()
        self.least_gap_m: float | None = None
        self.least_pair: tuple[str, ...] = ()
        self.held_ns = 0
        self.holds = 0
        self.deadlocks = 0
        self._lock = threading.RLock()
        self._checking = threading.Lock()   # held through a whole check, the sends included (not _lock)
        self._pending: dict[str, tuple] = {}   # victim -> its back-off (route, stop, other, clear_m, cycle, waited_ns)
        self._lag = CommandLag(config.command_lag_s, config.lag_memory_s)
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None

    # -- its thread ----------------------------------------------------------------------------
    def start(self, snapshots: Callable[[], list[Snapshot]]) -> None:
        """Check ``snapshots()`` every ``period_s`` on a thread of its own until :meth:`stop`."""
        if not self.config.enabled or self._thread is not None:
            return
        self._halt.clear()

        def loop() -> None:
            while not self._halt.wait(self.config.period_s):
                try:
                    self.check(time.monotonic_ns(), snapshots())
                except Exception:  # the run goes on; the next period tries again
                    log.exception("live separation check failed")
        self._thread = threading.Thread(target=loop, name="live-separation", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._halt.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    # -- what the coordinator tells -------------------------------------------------------------
    def plan_adopted(self, routes: dict[str, tuple], reason: str, timed: dict[str, tuple] | None = None) -> None:
        """A plan was adopted: ``routes`` the new waypoints per vehicle it gives a route to; ``timed``: per
        vehicle of a timed plan, its ``(times_s, holds_s)`` (the prediction then drives each leg at
        its planned speed)."""
        with self._lock:
            self._plan_adopted(routes, reason, timed or {})

    def _plan_adopted(self, routes, reason, timed) -> None:
        s = self._s
        if reason != PlanReason.DEADLOCK:
            s.demoted.clear()
            s.stop_at.clear()
        for v, wps in routes.items():
            s.priority[v] = priority_key(v, route_length_m(wps), v in s.demoted)
            t = timed.get(v)
            s.legs[v] = None if t is None or t[0] is None else leg_speeds_m_s(wps, t[0], t[1], self.speed_m_s)

    def start_held(self, assignments, positions: dict[str, tuple[float, float]], now_ns: int) -> set[str]:
        """Which of the rovers about to get ``assignments`` must wait before they start: each is
        decided as a mover from where it stands (``positions``) along its new route, the others
        stand. Those are held from the start (their bridges upload without starting) and started
        when their way is clear, as any held rover is let go."""
        if not self.config.enabled:
            return set()
        with self._lock:
            routes = {a.vehicle: ((float(positions[a.vehicle][0]), float(positions[a.vehicle][1])),)
                      + tuple(a.waypoints_xy) for a in assignments if a.vehicle in positions}
            bodies = [Body(vehicle=v, x_m=xy[0], y_m=xy[1], radius_m=self.radius_m, speed_m_s=self.speed_m_s,
                           route=routes.get(v), priority=self._s.priority.get(v, priority_key(v, 0.0)))
                      for v, xy in positions.items()]
            waits = {v: d for v, d in decide(bodies, self.config).items() if d.hold}
            versions = {a.vehicle: a.plan_version for a in assignments}
            for v, d in waits.items():
                why = f"before its start, for {d.blocker}: predicted gap {d.gap_m:.2f} m in {d.in_s:.1f} s"
                self._s.held[v] = Hold(since_ns=now_ns, blocker=d.blocker, taken_wall_ns=time.time_ns(),
                                       version=versions.get(v))
                self.holds += 1
                self.emit(VehicleHeld(vehicle=v, blocker=d.blocker or "", gap_m=d.gap_m, in_s=d.in_s, detail=why,
                                      method="not_started", t_s=self._t_s(now_ns)))
            return set(waits)

    def is_held(self, vehicle: str) -> bool:
        """Without the keeper's lock (one dict lookup, atomic): the coordinator's loop asks this for
        every vehicle at 5 Hz and must not wait while a check waits for a bridge's answer."""
        return vehicle in self._s.held

    def summary(self, now_ns: int | None = None) -> SeparationSummary:
        now = time.monotonic_ns() if now_ns is None else now_ns
        with self._lock:
            held = self.held_ns + sum(now - h.since_ns for h in self._s.held.values())
        return SeparationSummary(least_gap_m=None if self.least_gap_m is None else round(self.least_gap_m, 3),
                                 least_pair=self.least_pair, held_s=round(held / 1e9, 2), holds=self.holds,
                                 deadlocks=self.deadlocks)

    # -- the loop's call -----------------------------------------------------------------------
    def check(self, now_ns: int, snapshots: list[Snapshot]) -> None:
        """Decide under the keeper's lock, send the holds and resumes after releasing it (each may wait up
        to a command timeout for its bridge: :meth:`summary`, :meth:`plan_adopted` and :meth:`start_held`
        do not wait for them), then take in the answers and break wait cycles under the lock again."""
        if not self.config.enabled or not snapshots:
            return
        with self._checking:   # one check at a time: its thread's (or a test's)
            with self._lock:
                decisions, bodies = self._decide(now_ns, snapshots)
                commands = [(v, d, c) for v, d in decisions.items() if (c := self._command(v, d, now_ns))]
            replies: list = []
            try:
                for v, _, (action, why) in commands:
                    replies.append(self.send(v, action, why))
                    self._lag.seen(now_ns, time.monotonic_ns())
            finally:   # a send that raised: those answered before it are still taken in
                with self._lock:
                    for (v, d, (action, why)), reply in zip(commands, replies):
                        self._answered(v, d, action, why, reply, now_ns)
            with self._lock:
                self._break_waits(decisions, bodies, snapshots, now_ns)

    def _decide(self, now_ns: int, snapshots: list[Snapshot]) -> tuple[dict[str, Decision], list[Body]]:
        stops = self._s.stop_at and [b for b in (self._body(sn) for sn in snapshots) if b is not None]
        self._watch_gaps(snapshots)
        self._sync_with_bridges(snapshots, now_ns)
        for b in stops or ():   # bodies only where a back-off point is set (rare): the check runs every 50 ms
            if b.stop_at is not None and self._passed(b, stops):
                self._s.stop_at.pop(b.vehicle, None)  # the other has passed: its whole route is free again
        bodies = [b for b in (self._body(sn) for sn in snapshots) if b is not None]
        return decide(bodies, self.config, self._lag.s(now_ns) * self.time_scale), bodies

    def _body(self, sn: Snapshot) -> Body | None:
        st, a = sn.status, sn.assignment
        if st is None or not st.has_position:
            return None
        if sn.lost:
            return Body(vehicle=sn.vehicle, x_m=st.x_m, y_m=st.y_m, radius_m=self.radius_m + self.config.lost_margin_m)
        silent_s = self.silence_s(st)
        if silent_s > self.config.silent_after_s:   # where it was heard, or anywhere it could have driven since
            reach_m = max(self.speed_m_s, st.ground_speed_m_s or 0.0) * silent_s * self.time_scale
            return Body(vehicle=sn.vehicle, x_m=st.x_m, y_m=st.y_m,
                        radius_m=self.radius_m + self.config.lost_margin_m + reach_m)
        route, stop, stop_for, legs, (x, y) = None, None, None, None, (float(st.x_m), float(st.y_m))
        # on its mission: it may drive (not "armed": that comes with the 1 Hz heartbeat, a second late)
        if a is not None and st.plan_version == a.plan_version and not st.mission_finished:
            k = self._driving_to(sn.vehicle, st, a)
            route = ((x, y),) + tuple(a.waypoints_xy[k:])
            # where it is now: its status moved on by its age at the speed it reported
            age_s = min(max(time.time_ns() - st.time_ns, 0) / 1e9, self.config.max_age_s) * self.time_scale
            moved = advanced(route, min(st.ground_speed_m_s or 0.0, self.speed_m_s) * age_s)
            x, y = moved[0]
            dropped = len(route) - len(moved)
            planned = self._s.legs.get(sn.vehicle)
            if planned is not None and len(planned) == len(a.waypoints_xy) - 1:  # the leg it drives, then on
                legs = ((self.speed_m_s,) if k == 0 else ()) + tuple(planned[max(k - 1, 0):])
                legs = legs[dropped:]
            dwell = self._dwell(sn.vehicle, st, a, k, dropped)
            mark = self._s.stop_at.get(sn.vehicle)
            if mark is not None and mark.version == a.plan_version:
                stop, stop_for = max(mark.index - k + 1 - dropped, 0), mark.other
            route = moved
        return Body(vehicle=sn.vehicle, x_m=x, y_m=y, radius_m=self.radius_m, speed_m_s=self.speed_m_s,
                    route=route, priority=self._s.priority.get(sn.vehicle, priority_key(sn.vehicle, 0.0)),
                    held=sn.vehicle in self._s.held, starting=self._s.still_starting(sn.vehicle, st, time.monotonic_ns()),
                    stop_at=stop, stop_for=stop_for, leg_speeds_m_s=legs,
                    dwell_s=dwell if route is not None else None)

    def skipped(self, vehicle: str, version: int, to_waypoint: int) -> None:
        """The coordinator made waypoint ``to_waypoint`` of plan ``version`` the one ``vehicle`` drives to
        (a stalled rover's recovery): it is predicted along its route from there."""
        with self._lock:
            self._s.skipped[vehicle] = (version, to_waypoint)

    def _driving_to(self, v: str, st, a) -> int:
        """The index of the waypoint ``v`` drives to: the one after the last it reached, or the one it
        was skipped to."""
        k = max(st.waypoint_reached + 1, 0)
        skip = self._s.skipped.get(v)
        return max(k, skip[1]) if skip is not None and skip[0] == a.plan_version else k

    @staticmethod
    def silence_s(st) -> float:
        """Wall seconds since the rover's position was last heard: the status's own age, plus how old
        its position was when the bridge sent it."""
        return max(time.time_ns() - st.time_ns, 0) / 1e9 + (st.position_age_s or 0.0)

    def _dwell(self, v: str, st, a, k: int, dropped: int) -> tuple[float, ...] | None:
        """The waits at the points of ``v``'s route from where it stands: its plan's holds (its
        mission's waypoint hold times); where it stands, what is left of the one it is in (since
        it reached that waypoint, in simulated seconds), unless it has already moved on."""
        holds = a.holds_s
        mark = (a.plan_version, st.waypoint_reached)
        seen = self._s.reached.get(v)
        if seen is None or seen[:2] != mark:
            self._s.reached[v] = seen = (*mark, time.monotonic_ns())
        if not holds:
            return None
        here = 0.0
        if st.waypoint_reached >= 0 and (st.ground_speed_m_s or 0.0) < 0.1 and dropped == 0:
            waited_s = (time.monotonic_ns() - seen[2]) / 1e9 * self.time_scale
            here = max(float(holds[st.waypoint_reached]) - waited_s, 0.0)
        full = (here,) + tuple(float(h) for h in holds[k:])      # route[0], then the waypoints from k on
        return full if dropped == 0 else (0.0,) + full[dropped + 1:]  # moved on: mid-leg, then the rest

    def _passed(self, b: Body, bodies: list[Body]) -> bool:
        """Whether the rover ``b`` backed off for has passed: its corridor keeps clear of ``b``'s way
        back, and ``b``'s whole route is clear of everyone."""
        mark = self._s.stop_at[b.vehicle]
        other = next((o for o in bodies if o.vehicle == mark.other), None)
        if other is not None:
            cfg = self.config
            corridor = trajectory(other, times(cfg) * (cfg.corridor_s / cfg.horizon_s), truncate=False)
            if polyline_gap_m(corridor, mark.way_back) < mark.clear_m:
                return False
        return whole_route_clear(b, bodies, self.config)

    def _t_s(self, now_ns: int) -> float:
        return round((now_ns - self.t0_ns) / 1e9, 3)

    def _watch_gaps(self, snapshots: list[Snapshot]) -> None:
        """The least gap between two bodies as reported (a lost rover where it was last heard)."""
        seen = [(sn.vehicle, sn.status.x_m, sn.status.y_m, sn.lost) for sn in snapshots
                if sn.status is not None and sn.status.has_position]
        for i, (a, ax, ay, a_lost) in enumerate(seen):
            for b, bx, by, b_lost in seen[i + 1:]:
                if a_lost and b_lost:
                    continue
                gap = math.hypot(ax - bx, ay - by) - 2 * self.radius_m
                if self.least_gap_m is None or gap < self.least_gap_m:
                    self.least_gap_m, self.least_pair = gap, tuple(sorted((a, b)))

    def _sync_with_bridges(self, snapshots: list[Snapshot], now_ns: int) -> None:
        """A held rover its bridge no longer calls held (a new mission started it) is held no more; nor is
        one whose bridge never held it: a status sent after the hold was taken, on the mission the hold
        was for, that says not held and driving (it is decided as any driving rover)."""
        for sn in snapshots:
            h, st = self._s.held.get(sn.vehicle), sn.status
            if h is None or st is None:
                continue
            if sn.lost:
                self._released(sn.vehicle, now_ns, "lost")
            elif st.held and (h.version is None or st.plan_version == h.version):   # (not an older mission's)
                h.confirmed = True
            elif h.confirmed:
                self._released(sn.vehicle, now_ns, "new mission")
            elif (sn.assignment is not None and st.plan_version == sn.assignment.plan_version
                  and st.time_ns > h.taken_wall_ns and not st.mission_finished and (st.ground_speed_m_s or 0.0) > 0.2):
                log.warning("%s: its bridge does not hold it: taken as driving", sn.vehicle)
                self._released(sn.vehicle, now_ns, "its bridge does not hold it")

    def _command(self, v: str, d: Decision, now_ns: int) -> tuple[HoldAction, str] | None:
        """The hold or resume ``d`` asks of ``v``'s bridge and why; None: none to send now."""
        s = self._s
        unsure = v in s.unsure   # a hold whose answer was lost may have held the rover: resume it too
        if (d.hold == (v in s.held) and not unsure) or now_ns < s.retry_ns.get(v, 0):
            return None
        action = HoldAction.HOLD if d.hold else HoldAction.RESUME
        why = ("at its back-off point until the other has passed" if d.at_stop else
               f"for {d.blocker}: predicted gap {d.gap_m:.2f} m in {d.in_s:.1f} s" if d.hold else "way clear")
        return action, why

    def _answered(self, v: str, d: Decision, action: HoldAction, why: str, reply, now_ns: int) -> None:
        """The bridge's ``reply`` to the hold or resume of :meth:`_command`: the keeper's state and events."""
        s = self._s
        if not reply.ok:
            s.retry_ns[v] = now_ns + int(RETRY_S * 1e9)
            log.warning("%s: %s failed: %s", v, action, reply.error)
            if d.hold:
                s.unsure.add(v)
        else:
            s.unsure.discard(v)
        if d.hold:
            self.emit(VehicleHeld(vehicle=v, blocker=d.blocker or "", gap_m=d.gap_m, in_s=d.in_s, detail=why,
                                  method=reply.method, ok=reply.ok, error=reply.error, t_s=self._t_s(now_ns)))
            if reply.ok and v not in s.held:
                s.held[v] = Hold(since_ns=now_ns, blocker=d.blocker, taken_wall_ns=time.time_ns())
                self.holds += 1
        elif reply.ok and v in s.held:
            self._released(v, now_ns, why)
            s.let_go(v, now_ns)

    def _released(self, v: str, now_ns: int, why: str) -> None:
        h = self._s.held.pop(v)
        self.held_ns += now_ns - h.since_ns
        self.emit(VehicleReleased(vehicle=v, held_s=round((now_ns - h.since_ns) / 1e9, 3), detail=why,
                                  t_s=self._t_s(now_ns)))

    # -- wait cycles ---------------------------------------------------------------------------
    def _break_waits(self, decisions, bodies: list[Body], snapshots: list[Snapshot], now_ns: int) -> None:
        s = self._s
        by_id = {b.vehicle: b for b in bodies}
        silent = {sn.vehicle for sn in snapshots if not sn.lost and sn.status is not None
                  and sn.status.has_position and self.silence_s(sn.status) > self.config.silent_after_s}
        fixed = {b.vehicle for b in bodies if not b.moves}
        cycles = [c for c in wait_cycles(decisions, fixed)
                  if not silent & ({decisions[v].blocker for v in c} | set(c))]   # a silent rover: wait for the news
        s.stuck_since = {c: s.stuck_since.get(c, now_ns) for c in cycles}
        due = int(self.config.deadlock_after_s / self.time_scale * 1e9)
        for cycle, since in list(s.stuck_since.items()):
            if now_ns - since < due or self._pending.keys() & set(cycle):
                continue
            del s.stuck_since[cycle]
            self.deadlocks += 1
            # the lowest-ranked that can back off out of the other's way does; none (parked in a row, with
            # no track to back along, or a blocker that will not move): a replan from where they stand
            waits_for_fixed = any(decisions[v].blocker in fixed for v in cycle)
            for victim in () if waits_for_fixed else sorted(cycle, key=lambda v: by_id[v].priority, reverse=True):
                other = decisions[victim].blocker
                snap = next(sn for sn in snapshots if sn.vehicle == victim)
                way = self._back_off_way(by_id[other], snap)
                if way is not None:
                    self._back_off(victim, other, snap, way, cycle, now_ns - since)
                    break
            else:
                victim = max(cycle, key=lambda v: by_id[v].priority)
                other = next((decisions[v].blocker for v in cycle if decisions[v].blocker in fixed),
                             decisions[victim].blocker)
                log.warning("%s waits for %s, which will not move or cannot be backed away from: replanning",
                            victim, other)
                self.emit(DeadlockBroken(vehicles=cycle, moved=victim, other=other or "", action=DeadlockAction.REPLAN,
                                         waited_s=round((now_ns - since) / 1e9, 3), t_s=self._t_s(now_ns)))
                self.replan("deadlock")
                return

    def _back_off_way(self, other: Body, snap: Snapshot):
        """:func:`fleet.separation.back_off_way` for the rover of ``snap``, from the waypoint it drives to."""
        st, a = snap.status, snap.assignment
        k = self._driving_to(snap.vehicle, st, a)
        return back_off_way(self.config, self.radius_m, other, tuple(snap.track) + ((st.x_m, st.y_m),), a.waypoints_xy[k:])

    def _back_off(self, victim: str, other: str, snap: Snapshot, way, cycle, waited_ns: int) -> None:
        route, stop, clear_m = way
        log.warning("wait cycle %s: %s backs off %d waypoints to let %s pass", "/".join(cycle), victim, stop, other)
        self._s.demoted.add(victim)
        self._pending[victim] = (route, stop, other, clear_m, cycle, waited_ns)
        self.reroute(victim, route, PlanReason.DEADLOCK, snap.assignment.plan_version)   # the loop assigns it, then rerouted()

    def rerouted(self, victim: str, version: int | None, now_ns: int) -> None:
        """The coordinator's answer to a back-off: the plan version its bridge holds (None: not taken)."""
        with self._lock:
            pending = self._pending.pop(victim, None)
            if pending is None:
                return
            route, stop, other, clear_m, cycle, waited_ns = pending
            if version is not None:
                self._s.stop_at[victim] = BackOffStop(version=version, index=stop, other=other,
                                                way_back=route[stop:2 * stop + 1], clear_m=clear_m)
                held = self._s.held.get(victim)
                if held is not None and held.version != version:  # its bridge started the new mission
                    self._released(victim, now_ns, "new route (back-off)")
            self.emit(DeadlockBroken(vehicles=cycle, moved=victim, other=other, action=DeadlockAction.BACK_OFF, version=version,
                                     back_off_m=round(route_length_m(route[:stop + 1]), 2),
                                     waited_s=round(waited_ns / 1e9, 3), ok=version is not None,
                                     t_s=self._t_s(now_ns)))
