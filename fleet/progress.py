"""Progress monitoring: a rover that is alive but does not drive its mission is ``stalled``.

A rover's heartbeat and status may be fine while it makes no progress: stuck against
something, stopped a hair short of a waypoint it never reaches (seen on ArduPilot SITL),
held by someone, or driving off its path. The coordinator's loop hands
:meth:`ProgressMonitor.check` each vehicle's latest status and assignment every update
period; the monitor decides, per vehicle and plan version:

- **no progress**: no waypoint reached and under ``min_progress_m`` (0.5 m) gained along its
  route (the position projected on the route near the leg it drives) for longer than the leg's
  window: ``leg_time_factor`` (3) x the leg's length at the plan's speed + ``margin_s`` (5 s),
  never under ``min_window_s`` (10 s), plus the plan's hold at the waypoint it last reached (a
  planned wait, ``holds_s``, is no stall). The leg is the one to the waypoint the rover drives to
  (the longer of its planned length and the distance left from where the rover stood). Coming
  ``min_progress_m`` closer to that waypoint counts as progress too (a car looping back to a
  waypoint it missed);
- **off its path**: farther than the tolerance from every leg near the one it drives for
  ``off_path_s`` (2 s), once it has reached the plan's first waypoint (before, it drives there
  from wherever it went while the plan was made). The tolerance is the plan's clearance + the robot radius +
  ``gps_tolerance_m`` (0.5 m: SITL's GNSS is exact, an uncorrected receiver is not; an RTK
  fix would allow less).

Windows are simulated seconds: ``time_scale`` (simulated seconds per wall second, e.g. the
mock fleet's or a SITL's SPEEDUP; 1 for real rovers) converts them to the wall clock the
monitor runs on. A stall is answered first by a **recovery**: the rover is told to skip to the
waypoint after the one it cannot reach (``MAV_CMD_DO_SET_MISSION_CURRENT`` through its bridge,
:mod:`fleet.commands`; the last waypoint is given again). It has recovered when it reaches a
waypoint, or when it is on its path and has gained ``min_progress_m`` along it, within a second
window (for the leg from where it stands to the waypoint it was sent to). If not, it is
**given up**: declared lost with cause ``stalled`` and its unseen work replanned for the others,
as after a dropout. At most ``max_recoveries`` (2) recoveries per vehicle and plan; a further
stall of that plan is given up at once.

A rover judged is one holding the assignment's plan version, not finished; a rover whose
status is of another version (an upload under way) is not judged, and its tracking starts over.
Only new statuses are judged: time in which none arrived (the coordinator's link down, a rover
about to be declared lost by silence) does not count towards a window, nor time in which the
rover was held by live separation (:mod:`fleet.livesep`): a hold is a wait, not a stall.
Every stall, recovery and outcome goes out as a typed event (``VehicleStalled``,
``RecoveryTried``, ``StallCleared``; then ``VehicleLost`` with cause ``stalled``) and is kept as
a :class:`StallRecord` for the run's summary.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

import numpy as np

from fleet.events import FleetEvent, RecoveryTried, StallCleared, VehicleStalled
from fleet.records import Assignment, VehicleStatus
from fleet.dropout import Loss
from fleet.variants import Cause, StallOutcome, StallReason

log = logging.getLogger(__name__)

NO_PROGRESS, OFF_PATH = StallReason.NO_PROGRESS, StallReason.OFF_PATH


@dataclass(frozen=True, kw_only=True)
class ProgressConfig:
    """Thresholds of progress monitoring; times in simulated seconds, lengths in metres."""

    enabled: bool = True
    min_progress_m: float = 0.5
    leg_time_factor: float = 3.0
    margin_s: float = 5.0
    min_window_s: float = 10.0
    off_path_s: float = 2.0
    gps_tolerance_m: float = 0.5
    max_recoveries: int = 2
    command_timeout_s: float = 3.0  # wall seconds to wait for the bridge's answer to a skip

    def __post_init__(self) -> None:
        for name in ("min_progress_m", "leg_time_factor", "min_window_s", "off_path_s", "command_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"progress {name}={getattr(self, name)!r} must be > 0")
        for name in ("margin_s", "gps_tolerance_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"progress {name}={getattr(self, name)!r} must be >= 0")
        if not isinstance(self.max_recoveries, int) or self.max_recoveries < 0:
            raise ValueError(f"progress max_recoveries={self.max_recoveries!r} must be an integer >= 0")


@dataclass(frozen=True, kw_only=True)
class StallRecord:
    """One stall of a run and how it ended (``outcome``: ``recovered``, ``lost`` or ``open``)."""

    vehicle: str
    version: int
    reason: StallReason
    detail: str
    waypoint: int
    t_s: float
    recovery: str = ""      # "skip 4 -> 5", "" when none was tried
    recovery_ok: bool = False
    outcome: StallOutcome = StallOutcome.OPEN
    outcome_t_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", StallReason(self.reason))
        object.__setattr__(self, "outcome", StallOutcome(self.outcome))

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "version": self.version, "reason": self.reason, "detail": self.detail,
                "waypoint": self.waypoint, "t_s": self.t_s, "recovery": self.recovery,
                "recovery_ok": self.recovery_ok, "outcome": self.outcome, "outcome_t_s": self.outcome_t_s}

    def line(self) -> str:
        end = {StallOutcome.RECOVERED: "recovered", StallOutcome.LOST: "given up (lost)",
               StallOutcome.OPEN: "still open"}[self.outcome]
        at = f" at {self.outcome_t_s:.1f} s" if self.outcome_t_s is not None else ""
        rec = f"; {self.recovery} ({'done' if self.recovery_ok else 'failed'})" if self.recovery else ""
        return (f"stalled: {self.vehicle} at {self.t_s:.1f} s, plan v{self.version}, towards waypoint "
                f"{self.waypoint}: {self.reason} ({self.detail}){rec}; {end}{at}")


@dataclass(frozen=True)
class Route:
    """A mission's waypoints and the arc length at each (metres, map frame)."""

    points: np.ndarray          # (n, 2)
    arc_m: np.ndarray           # (n,)

    @staticmethod
    def of(waypoints) -> "Route":
        pts = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
        return Route(pts, np.concatenate([[0.0], np.cumsum(seg)]))

    @property
    def n(self) -> int:
        return len(self.points)

    def target(self, waypoint_reached: int) -> int:
        """The waypoint a rover that reached ``waypoint_reached`` (-1: none yet) drives to: 0 first
        (where it stood when the plan was made; it may have moved on since)."""
        return int(min(max(waypoint_reached + 1, 0), self.n - 1))

    def leg_m(self, target: int) -> float:
        return float(self.arc_m[target] - self.arc_m[target - 1]) if target > 0 else 0.0

    def locate(self, x_m: float, y_m: float, target: int, before: int = 3, after: int = 8) -> tuple[float, float]:
        """(arc length of the nearest point, distance to it) over the legs near the one ending at
        ``target``: legs ``target - before`` to ``target + after``."""
        if self.n == 1:
            return 0.0, float(math.hypot(x_m - self.points[0, 0], y_m - self.points[0, 1]))
        lo = max(0, target - 1 - before)
        hi = min(self.n - 1, target + after)
        a = self.points[lo:hi]
        b = self.points[lo + 1:hi + 1]
        d = b - a
        L2 = (d ** 2).sum(axis=1)
        p = np.array([x_m, y_m])
        t = np.where(L2 > 0, ((p - a) * d).sum(axis=1) / np.where(L2 > 0, L2, 1.0), 0.0).clip(0.0, 1.0)
        q = a + t[:, None] * d
        dist = np.linalg.norm(q - p, axis=1)
        k = int(np.argmin(dist))
        return float(self.arc_m[lo + k] + t[k] * math.sqrt(L2[k])), float(dist[k])


@dataclass
class _Track:
    """What the monitor keeps per vehicle for the plan version it is tracking."""

    version: int
    route: Route
    anchor_ns: int
    anchor_arc_m: float
    anchor_reached: int
    window_ns: int
    anchor_left_m: float = 0.0
    off_since_ns: int | None = None
    recovering: bool = False
    recovery_ns: int = 0
    recovery_arc_m: float = 0.0
    recovery_reached: int = -1
    recovery_left_m: float = 0.0
    skip_to: int = 0
    recoveries: int = 0
    holds_s: tuple[float, ...] = ()  # the plan's hold at each waypoint (simulated seconds)
    status_ns: int = 0          # the sender's time of the last status judged
    checked_ns: int = 0         # when it was judged (monotonic)
    stall: int | None = None    # index into ProgressMonitor.stalls of the open stall


def _shift(tr: "_Track", now: int) -> None:
    """Move ``tr``'s windows by the time since it was last checked (time that does not count)."""
    gap = now - tr.checked_ns
    tr.anchor_ns += gap
    tr.recovery_ns += gap
    tr.off_since_ns = None if tr.off_since_ns is None else tr.off_since_ns + gap
    tr.checked_ns = now


def _left_m(route: Route, target: int, st) -> float:
    """How far the rover stands from waypoint ``target`` (straight line)."""
    return float(np.hypot(*(route.points[target] - (st.x_m, st.y_m))))


@dataclass(frozen=True)
class Observation:
    """One vehicle's latest status and its current assignment, as the loop hands them over."""

    status: VehicleStatus
    assignment: Assignment | None
    held: bool = False  # held by live separation (fleet.livesep): waiting is not stalling


class ProgressMonitor:
    """Decides which vehicles are stalled, tries their recovery, gives them up.

    ``emit(event)`` publishes events; ``skip(vehicle, version, to_waypoint) -> (ok, error)``
    asks the vehicle's bridge to drive on to that waypoint; ``declare(vehicle, now_ns, detail)``
    makes what :meth:`check` returns for a rover given up (cause ``stalled``; None: nothing): by default
    the :class:`fleet.dropout.Loss` found, which the coordinator declares (:meth:`find`).
    ``t0_ns`` (monotonic) is when the run began, for the events' ``t_s``.
    """

    def __init__(self, config: ProgressConfig, *, speed_m_s: float, clearance_m: float, robot_radius_m: float,
                 time_scale: float, emit: Callable[[FleetEvent], None],
                 skip: Callable[[str, int, int], tuple[bool, str]],
                 declare: Callable[[str, int, str], object] | None = None, t0_ns: int = 0) -> None:
        if not speed_m_s > 0 or not time_scale > 0:
            raise ValueError(f"speed_m_s={speed_m_s!r} and time_scale={time_scale!r} must be > 0")
        self.config = config
        self.speed_m_s = float(speed_m_s)
        self.time_scale = float(time_scale)
        self.tolerance_m = float(clearance_m) + float(robot_radius_m) + config.gps_tolerance_m
        self.emit = emit
        self.skip = skip
        self.declare = declare or (lambda v, now_ns, detail: Loss(v, Cause.STALLED, now_ns, detail))
        self.t0_ns = t0_ns
        self.stalls: list[StallRecord] = []
        self._tracks: dict[str, _Track] = {}

    # -- time ---------------------------------------------------------------------------------
    def _wall_ns(self, sim_s: float) -> int:
        return int(sim_s / self.time_scale * 1e9)

    def _t_s(self, now_ns: int) -> float:
        return round((now_ns - self.t0_ns) / 1e9, 3)

    def window_s(self, distance_m: float) -> float:
        """The no-progress window (simulated seconds) of a leg of ``distance_m``."""
        c = self.config
        return max(c.min_window_s, c.leg_time_factor * distance_m / self.speed_m_s + c.margin_s)

    # -- the loop's call --------------------------------------------------------------------------
    def check(self, now_ns: int, observations: Mapping[str, Observation]) -> list:
        """Judge every vehicle once; the losses (cause ``stalled``) of those given up."""
        if not self.config.enabled:
            return []
        losses = []
        for v, ob in observations.items():
            loss = self._check_one(v, ob, now_ns)
            if loss:
                losses.append(loss)
        return losses

    def find(self, now_ns: int, fleet) -> list:
        """The rovers given up at ``now_ns`` (:class:`fleet.detectors.FailureDetector`): ``fleet``'s
        observations judged (:meth:`check`) while rovers are judged, otherwise the time paused."""
        if not fleet.judging:
            self.pause(now_ns)
            return []
        return self.check(now_ns, fleet.observations)

    def pause(self, now_ns: int) -> None:
        """Nobody is judged now (our own link is down or just back): the time since each track's
        last check does not count towards its windows."""
        for tr in self._tracks.values():
            _shift(tr, now_ns)

    def forget(self, vehicle: str) -> None:
        """Stop tracking ``vehicle`` (lost by another signal); its open stall stays open."""
        self._tracks.pop(vehicle, None)

    def _check_one(self, v: str, ob: Observation, now: int):
        st, a = ob.status, ob.assignment
        if st is None or a is None or not st.has_position:
            return None
        if st.plan_version != a.plan_version or st.mission_finished:
            self._tracks.pop(v, None)
            return None
        tr = self._tracks.get(v)
        route = tr.route if tr is not None and tr.version == a.plan_version else Route.of(a.waypoints_xy)
        target = route.target(st.waypoint_reached)
        arc, off = route.locate(st.x_m, st.y_m, target)
        if tr is None or tr.version != a.plan_version:
            tr = self._tracks[v] = self._new_track(a.plan_version, route, now, arc, st, target,
                                                   a.holds_s or ())
            tr.status_ns, tr.checked_ns = st.time_ns, now
            return None
        if st.time_ns == tr.status_ns or ob.held or st.held or st.awaiting_mission or st.assigning:
            # no news (a link outage), held for another rover, at the end of its first items while its
            # bridge uploads the rest, or held by its bridge while it is handed a mission (the start
            # of a new one takes seconds on a slow link): that time does not count
            _shift(tr, now)
            return None
        tr.status_ns, tr.checked_ns = st.time_ns, now
        if tr.recovering:
            return self._judge_recovery(v, tr, st, now, arc, off, target)
        step = self.config.min_progress_m
        if (st.waypoint_reached > tr.anchor_reached or arc >= tr.anchor_arc_m + step
                or _left_m(tr.route, target, st) <= tr.anchor_left_m - step):
            self._re_anchor(tr, now, arc, st, target)
        # on its way to waypoint 0 (where it stood at planning time) it is not on a leg yet
        off_path = off > self.tolerance_m and st.waypoint_reached >= 0
        tr.off_since_ns = (tr.off_since_ns or now) if off_path else None
        if tr.off_since_ns is not None and now - tr.off_since_ns >= self._wall_ns(self.config.off_path_s):
            detail = (f"{off:.2f} m from its path (tolerance {self.tolerance_m:.2f} m) for "
                      f"{(now - tr.off_since_ns) * self.time_scale / 1e9:.1f} s")
            return self._stalled(v, tr, st, now, OFF_PATH, detail, target, arc)
        if now - tr.anchor_ns >= tr.window_ns:
            gained = max(0.0, arc - tr.anchor_arc_m)
            detail = (f"{gained:.2f} m along its route and no waypoint reached in "
                      f"{(now - tr.anchor_ns) * self.time_scale / 1e9:.1f} s "
                      f"(window {tr.window_ns * self.time_scale / 1e9:.1f} s)")
            return self._stalled(v, tr, st, now, NO_PROGRESS, detail, target, arc)
        return None

    def _new_track(self, version, route, now, arc, st, target, holds_s=()) -> _Track:
        tr = _Track(version=version, route=route, anchor_ns=now, anchor_arc_m=arc,
                    anchor_reached=st.waypoint_reached, window_ns=0, holds_s=tuple(holds_s))
        self._re_anchor(tr, now, arc, st, target)
        return tr

    def _re_anchor(self, tr: _Track, now: int, arc: float, st, target: int) -> None:
        left = _left_m(tr.route, target, st)
        tr.anchor_ns, tr.anchor_arc_m, tr.anchor_reached, tr.anchor_left_m = now, arc, st.waypoint_reached, left
        # a planned hold at the waypoint it stands at (its departure offset at the start) is no stall
        at = max(st.waypoint_reached, 0)
        hold_s = tr.holds_s[at] if at < len(tr.holds_s) else 0.0
        tr.window_ns = self._wall_ns(self.window_s(max(tr.route.leg_m(target), left)) + hold_s)

    # -- stalls, recoveries, giving up -----------------------------------------------------------
    def _stalled(self, v, tr: _Track, st, now, reason, detail, target, arc):
        t_s = self._t_s(now)
        log.warning("%s stalled (%s): %s", v, reason, detail)
        self.emit(VehicleStalled(vehicle=v, reason=reason, detail=detail, version=tr.version, waypoint=target,
                                 t_s=t_s))
        self.stalls.append(StallRecord(vehicle=v, version=tr.version, reason=reason, detail=detail,
                                       waypoint=target, t_s=t_s))
        tr.stall = len(self.stalls) - 1
        if tr.recoveries >= self.config.max_recoveries:
            return self._give_up(v, tr, now, f"{reason}: {detail}; {tr.recoveries} recoveries of plan "
                                              f"v{tr.version} already tried")
        to = min(target + 1, tr.route.n - 1)
        ok, error = self.skip(v, tr.version, to)
        tr.recoveries += 1
        self.emit(RecoveryTried(vehicle=v, action="skip", version=tr.version, from_waypoint=target, to_waypoint=to,
                                ok=ok, error=error, t_s=self._t_s(now)))
        self.stalls[tr.stall] = replace(self.stalls[tr.stall], recovery=f"skip {target} -> {to}", recovery_ok=ok)
        left = _left_m(tr.route, to, st)
        tr.recovery_left_m = left
        tr.recovering = True
        tr.recovery_ns, tr.recovery_arc_m, tr.recovery_reached = now, arc, st.waypoint_reached
        tr.skip_to = to
        tr.window_ns = self._wall_ns(self.window_s(left))
        tr.off_since_ns = None
        return None

    def _judge_recovery(self, v, tr: _Track, st, now, arc, off, target):
        reached = st.waypoint_reached > tr.recovery_reached
        step = self.config.min_progress_m
        along = arc >= tr.recovery_arc_m + step and off <= self.tolerance_m
        closer = _left_m(tr.route, tr.skip_to, st) <= tr.recovery_left_m - step
        if reached or along or closer:
            detail = (f"reached waypoint {st.waypoint_reached}" if reached
                      else f"{arc - tr.recovery_arc_m:.2f} m along its route" if along
                      else f"{tr.recovery_left_m - _left_m(tr.route, tr.skip_to, st):.2f} m closer to waypoint "
                           f"{tr.skip_to}")
            log.info("%s recovered: %s", v, detail)
            self.emit(StallCleared(vehicle=v, version=tr.version, detail=detail, t_s=self._t_s(now)))
            if tr.stall is not None:
                self.stalls[tr.stall] = replace(self.stalls[tr.stall], outcome=StallOutcome.RECOVERED,
                                                outcome_t_s=self._t_s(now))
            tr.recovering, tr.stall, tr.off_since_ns = False, None, None
            self._re_anchor(tr, now, arc, st, target)
            return None
        if now - tr.recovery_ns < tr.window_ns:
            return None
        rec = self.stalls[tr.stall] if tr.stall is not None else None
        what = f"{rec.reason} ({rec.detail})" if rec is not None else "stalled"
        return self._give_up(v, tr, now, f"{what}; still no progress {tr.window_ns * self.time_scale / 1e9:.1f} s "
                                          f"after the skip to waypoint {tr.skip_to}")

    def _give_up(self, v, tr: _Track, now, detail):
        loss = self.declare(v, now, detail)
        if tr.stall is not None:
            self.stalls[tr.stall] = replace(self.stalls[tr.stall], outcome=StallOutcome.LOST, outcome_t_s=self._t_s(now))
        self._tracks.pop(v, None)
        return loss
