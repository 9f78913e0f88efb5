"""Live separation, the pure part: predict where every rover will be, decide who waits.

Each rover is a disc (:class:`Body`): where it stands, its radius, and, when it drives its
mission, its remaining route (where it stands, then the waypoints of its plan from the one it
drives to on) at its speed. :func:`decide` predicts every body over the next ``horizon_s``
(simulated seconds; sampled every ``step_s``) and decides, in priority order, who drives on and
who is held:

- a body that cannot yield (lost, finished, uploading, not on its mission) stands where it is and
  is decided first;
- then the movers, highest priority first. A mover may drive on when its predicted path keeps its
  body at least ``separation_m`` from every body decided before it (as decided: driving or
  standing) and from where every mover still undecided stands now (it may yet be held there).
  Otherwise it is held, and its ``blocker`` is the body it would come too close to. A mover that
  is held now needs ``release_margin_m`` more before it may go again, so holds do not flap.

Two predicted positions are compared within a time window of ``time_slack`` x t + ``time_slack_s``
(the rovers keep their speed only so well). A path that comes no closer than the rovers are now
is no conflict (two rovers parked closer than the separation may drive apart).

**Priority** (:func:`priority_key`): a rover moved by a broken deadlock ranks below every
other; then the longer route of the current plan goes first (it decides the makespan: the shorter
one has the slack to wait); then the lower vehicle id.

**Wait cycles** (:func:`wait_cycles`): a held rover whose blocker is held for it in turn
(head-on in a one-lane aisle; a rover stopped at its back-off point is held for the one it waits
for there), or whose blocker will never move (lost, finished), waits for ever;
the caller breaks such a wait (:mod:`fleet.livesep`) with :func:`back_off_route`: the lower-ranked
rover drives back along its own track until it stands clear of the other's corridor, stops
there (``stop_at``: it is held ``stop_lead_s`` before it) until the caller sees the other has
passed, then drives its route again.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


DEFAULT_BODY_RADIUS_M = 0.3  # the mock rover's body (RoverSpec.robot_radius_m), the rovers


@dataclass(frozen=True, kw_only=True)
class SeparationConfig:
    """Tuning of live separation; lengths in metres, times in simulated seconds."""

    enabled: bool = True
    body_radius_m: float | None = None
    """Each rover's body, a disc of this radius; None: the vehicle model's ``robot_radius_m``, or
    :data:`DEFAULT_BODY_RADIUS_M` where that is 0 (not given)."""
    period_s: float = 0.05
    """Wall seconds between two checks (the coordinator's loop)."""
    max_age_s: float = 0.5
    """A status is moved on along its route by its age (at most this, wall seconds) at its speed."""
    separation_m: float = 0.3
    horizon_s: float = 5.0
    step_s: float = 0.25
    time_slack: float = 0.1
    time_slack_s: float = 0.3
    release_margin_m: float = 0.2
    deadlock_after_s: float = 3.0
    """A wait cycle (or a wait for a body that will not move) lasting this long is broken."""
    silent_after_s: float = 0.5
    """Wall seconds (a couple of status periods at 5 Hz): a rover whose position is older than this is,
    until it is heard again or declared lost, anywhere it could have driven since (a disc growing at
    its speed), and the others are held out of that."""
    lost_margin_m: float = 0.2
    """Added to a lost rover's radius: its last position is known only so well."""
    command_lag_s: float = 0.1
    """Wall seconds a hold or resume is taken to need to act (from the check that decides it to the
    bridge's answer) until the keeper has measured some: then the longest of the last ``lag_memory_s``,
    at least this."""
    lag_memory_s: float = 10.0
    stop_lead_s: float = 0.5
    """A rover that must stop at its back-off point is held this long (at its speed) before it."""
    corridor_s: float = 12.0
    """How far ahead (at its speed) the corridor of the rover that passes reaches, for a back-off."""

    def radius_m(self, robot_radius_m: float) -> float:
        """The body radius for a vehicle model's ``robot_radius_m``."""
        if self.body_radius_m is not None:
            return float(self.body_radius_m)
        return float(robot_radius_m) if robot_radius_m > 0 else DEFAULT_BODY_RADIUS_M

    def __post_init__(self) -> None:
        for name in ("horizon_s", "step_s", "deadlock_after_s", "period_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"separation {name}={getattr(self, name)!r} must be > 0")
        if self.body_radius_m is not None and not self.body_radius_m >= 0:
            raise ValueError(f"separation body_radius_m={self.body_radius_m!r} must be >= 0 (or None)")
        for name in ("separation_m", "time_slack", "time_slack_s", "release_margin_m", "lost_margin_m", "max_age_s", "silent_after_s",
                     "stop_lead_s", "corridor_s", "command_lag_s", "lag_memory_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"separation {name}={getattr(self, name)!r} must be >= 0")


@dataclass(frozen=True, kw_only=True)
class Body:
    """One rover now. ``route``: where it will drive, starting where it stands (None: it stands);
    ``stop_at``: an index into ``route`` where it stops unless the whole route is clear."""

    vehicle: str
    x_m: float
    y_m: float
    radius_m: float
    speed_m_s: float = 1.0
    route: tuple[tuple[float, float], ...] | None = None
    priority: tuple = ()
    held: bool = False
    stop_at: int | None = None
    leg_speeds_m_s: tuple[float, ...] | None = None
    """Per leg of ``route`` (route[j] to route[j + 1]): its speed from the plan's ``times_s``; None:
    ``speed_m_s`` on every leg."""
    starting: bool = False
    """Let go (or started) and not yet seen moving: it may start later than its resume was answered."""
    stop_for: str | None = None
    """The rover it stops at ``stop_at`` for (it waits there until that one has passed)."""
    dwell_s: tuple[float, ...] | None = None
    """Per point of ``route``: how long it stands there before it leaves (the plan's ``holds_s``, which
    its mission carries as waypoint hold times; at ``route[0]`` what is left of the one it is in)."""

    @property
    def moves(self) -> bool:
        return self.route is not None and len(self.route) > 1


@dataclass(frozen=True, kw_only=True)
class Decision:
    """What :func:`decide` says for one mover: ``hold`` or drive on; why (``blocker``, the least
    predicted gap ``gap_m`` and when, ``in_s``); ``at_stop``: held at its back-off point."""

    vehicle: str
    hold: bool
    blocker: str | None = None
    gap_m: float | None = None
    in_s: float | None = None
    at_stop: bool = False


def priority_key(vehicle: str, route_m: float, demoted: bool = False) -> tuple:
    """Smaller goes first (see the module doc)."""
    return (1 if demoted else 0, -round(float(route_m), 3), vehicle)


def route_length_m(points) -> float:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def along(points, distances_m: np.ndarray) -> np.ndarray:
    """Positions ``distances_m`` along the polyline ``points`` (standing at its end after it)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) == 1:
        return np.repeat(p, len(distances_m), axis=0)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    d = np.clip(distances_m, 0.0, arc[-1])
    return np.column_stack([np.interp(d, arc, p[:, 0]), np.interp(d, arc, p[:, 1])])


def advanced(route, distance_m: float) -> tuple[tuple[float, float], ...]:
    """``route`` from the point ``distance_m`` along it on (a status moved on by its age)."""
    p = np.asarray(route, dtype=float).reshape(-1, 2)
    if distance_m <= 0 or len(p) < 2:
        return tuple(map(tuple, p))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    k = int(np.searchsorted(arc, distance_m, side="right"))
    if k >= len(p):
        return (tuple(p[-1]),)
    here = along(p, np.array([distance_m]))[0]
    return ((float(here[0]), float(here[1])),) + tuple(map(tuple, p[k:]))


def leg_speeds_m_s(waypoints, times_s, holds_s, speed_m_s: float) -> tuple[float, ...]:
    """The speed of each leg (waypoint i to i + 1) of a timed route: its length over the time from
    leaving waypoint i (after its hold) to arriving at i + 1, between a fifth of ``speed_m_s`` and it."""
    p = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    t = np.asarray(times_s, dtype=float)
    h = np.zeros(len(t)) if holds_s is None else np.asarray(holds_s, dtype=float)
    legs = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dt = np.diff(t) - h[:-1]
    v = np.where(dt > 1e-6, legs / np.where(dt > 1e-6, dt, 1.0), speed_m_s)
    return tuple(float(x) for x in np.clip(v, 0.2 * speed_m_s, speed_m_s))


def times(config: SeparationConfig) -> np.ndarray:
    return np.arange(0.0, config.horizon_s + 1e-9, config.step_s)


def trajectory(body: Body, t_s: np.ndarray, *, truncate: bool = True) -> np.ndarray:
    """Where ``body`` is at each of ``t_s`` if it drives on (standing if it does not move);
    ``truncate``: it stops at its ``stop_at`` point."""
    if not body.moves:
        return np.tile([body.x_m, body.y_m], (len(t_s), 1))
    route = body.route[:body.stop_at + 1] if truncate and body.stop_at is not None else body.route
    if body.leg_speeds_m_s is None and not any(body.dwell_s or ()):
        return along(route, body.speed_m_s * t_s)
    p = np.asarray(route, dtype=float).reshape(-1, 2)
    legs = np.linalg.norm(np.diff(p, axis=0), axis=1)
    speeds = np.full(len(legs), body.speed_m_s) if body.leg_speeds_m_s is None else \
        np.asarray(body.leg_speeds_m_s[:len(legs)], dtype=float)
    dwell = np.zeros(len(p)) if body.dwell_s is None else np.asarray(body.dwell_s[:len(p)], dtype=float)
    knots_t, knots_p, t = [], [], 0.0          # (time, point): arriving, and leaving after a dwell
    for j in range(len(p)):
        knots_t.append(t)
        knots_p.append(p[j])
        if dwell[j] > 0:
            t += float(dwell[j])
            knots_t.append(t)
            knots_p.append(p[j])
        if j < len(legs):
            t += float(legs[j] / max(speeds[j], 1e-3))
    kt, kp = np.asarray(knots_t), np.asarray(knots_p)
    return np.column_stack([np.interp(t_s, kt, kp[:, 0]), np.interp(t_s, kt, kp[:, 1])])


def standing(body: Body, t_s: np.ndarray) -> np.ndarray:
    return np.tile([body.x_m, body.y_m], (len(t_s), 1))


def least_gap(p: np.ndarray, q: np.ndarray, t_s: np.ndarray, clearance_m: float,
              config: SeparationConfig, late_s: float = 0.0) -> tuple[float, float]:
    """(least gap between bodies, when) of paths ``p`` and ``q`` (centres at ``t_s``), comparing
    positions within the time window; ``clearance_m``: the two radii; ``late_s``: the window widened
    by this much (a rover about to be let go starts up to that late)."""
    d = np.linalg.norm(p[:, None, :] - q[None, :, :], axis=2) - clearance_m
    window = np.abs(t_s[:, None] - t_s[None, :]) <= config.time_slack * t_s[:, None] + config.time_slack_s + late_s
    d = np.where(window, d, np.inf)
    i = int(np.argmin(d.min(axis=1)))
    return float(d[i].min()), float(t_s[i])


def _conflict(p, q, t_s, a: Body, b: Body, threshold_m: float, config: SeparationConfig, late_s: float = 0.0):
    """(gap, when) if path ``p`` of ``a`` comes closer than ``threshold_m`` to path ``q`` of ``b``
    and closer than they are now; else None."""
    clearance = a.radius_m + b.radius_m
    gap, when = least_gap(p, q, t_s, clearance, config, late_s)
    now = math.hypot(a.x_m - b.x_m, a.y_m - b.y_m) - clearance
    return (gap, when) if gap < threshold_m and gap < now - 0.02 else None


def decide(bodies: list[Body], config: SeparationConfig, lag_s: float = 0.0) -> dict[str, Decision]:
    """Who of the moving ``bodies`` drives on and who is held (see the module doc). ``lag_s``
    (simulated seconds): how long a hold or a resume sent now takes to act. A rover driving now that
    is to be held drives on that long before it stands (the others are decided against that); a rover
    held now that is let go starts anywhere within that time (its path is compared with a time window
    that much wider), and the others keep clear of where it stands as well until it has been let go and
    seen moving (``Body.starting``)."""
    t_s = times(config)
    fixed = [b for b in bodies if not b.moves]
    movers = sorted((b for b in bodies if b.moves), key=lambda b: b.priority)
    decided: list[tuple[Body, np.ndarray, float]] = [(b, standing(b, t_s), 0.0) for b in fixed]
    out: dict[str, Decision] = {}
    for k, m in enumerate(movers):
        threshold = config.separation_m + (config.release_margin_m if m.held else 0.0)
        go = trajectory(m, t_s)
        # against a body that stands, when does not matter, only how far: at full speed, without its planned
        # waits (the plan's slower legs, accelerations and turns smeared in, are only what it may do)
        reach = go if m.leg_speeds_m_s is None and not any(m.dwell_s or ()) else \
            trajectory(dataclasses.replace(m, leg_speeds_m_s=None, dwell_s=None), t_s)
        late = lag_s if m.held or m.starting else 0.0
        others = decided + [(b, standing(b, t_s), 0.0) for b in movers[k + 1:]]
        worst = None
        for b, q, b_late in others:
            path = reach if np.all(q == q[0]) else go
            hit = _conflict(path, q, t_s, m, b, threshold, config, late + b_late)
            if hit is not None and (worst is None or hit[0] < worst[1][0]):
                worst = (b, hit)
        at_stop = worst is None and _must_stop(m, config)
        hold = worst is not None or at_stop
        blocker = worst[0].vehicle if worst else m.stop_for if at_stop else None
        out[m.vehicle] = Decision(vehicle=m.vehicle, hold=hold, blocker=blocker,
                                  gap_m=round(worst[1][0], 3) if worst else None,
                                  in_s=round(worst[1][1], 2) if worst else None, at_stop=at_stop)
        if hold:
            decided.append((m, standing(m, t_s) if m.held else halted(go, t_s, lag_s), 0.0))
        else:   # one held now stands until its resume is done (that may fail, or take a while), and one
            # let go until it is seen moving (a mission's start takes a while more): both
            decided.extend([(m, go, late)] + ([(m, standing(m, t_s), 0.0)] if m.held or m.starting else []))
    return out


def halted(path: np.ndarray, t_s: np.ndarray, after_s: float) -> np.ndarray:
    """``path`` (positions at ``t_s``) driven for ``after_s``, then standing where it got to."""
    if after_s <= 0:
        return np.repeat(path[:1], len(t_s), axis=0)
    stop = np.column_stack([np.interp(after_s, t_s, path[:, 0]), np.interp(after_s, t_s, path[:, 1])])
    return np.where((t_s <= after_s)[:, None], path, stop)


def _must_stop(m: Body, config: SeparationConfig) -> bool:
    """A mover with a back-off point (still set: the other has not passed) stops when it is about to
    reach it."""
    if m.stop_at is None:
        return False
    left_m = route_length_m(((m.x_m, m.y_m),) + tuple(m.route[1:m.stop_at + 1]))
    return left_m <= m.speed_m_s * config.stop_lead_s


def whole_route_clear(m: Body, bodies: list[Body], config: SeparationConfig) -> bool:
    """Whether ``m``'s whole route (past its stop point) is clear of every other body driving on."""
    t_s = times(config)
    whole = trajectory(m, t_s, truncate=False)
    threshold = config.separation_m + config.release_margin_m
    return all(_conflict(whole, trajectory(b, t_s), t_s, m, b, threshold, config) is None
               for b in bodies if b.vehicle != m.vehicle)


def wait_cycles(decisions: dict[str, Decision], fixed: set[str]) -> list[tuple[str, ...]]:
    """The waits that cannot end by themselves: each a tuple of the held vehicles in it (a cycle
    of blockers, or a held rover blocked by one of ``fixed``, the bodies that will not move)."""
    out, seen = [], set()
    for v, d in decisions.items():
        if not d.hold or d.blocker is None or v in seen:
            continue
        chain, cur = [v], d.blocker
        while cur in decisions and decisions[cur].hold and decisions[cur].blocker is not None and cur not in chain:
            chain.append(cur)
            cur = decisions[cur].blocker
        if cur in chain or cur in fixed:
            cycle = tuple(chain[chain.index(cur):]) if cur in chain else tuple(chain)
            if not seen.intersection(cycle):
                out.append(cycle)
                seen.update(cycle)
    return out


def _point_polyline_m(p: np.ndarray, poly: np.ndarray) -> float:
    if len(poly) == 1:
        return float(np.linalg.norm(p - poly[0]))
    a, b = poly[:-1], poly[1:]
    d = b - a
    L2 = (d ** 2).sum(axis=1)
    t = np.where(L2 > 0, ((p - a) * d).sum(axis=1) / np.where(L2 > 0, L2, 1.0), 0.0).clip(0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * d - p, axis=1).min())


def polyline_gap_m(points, poly) -> float:
    """The least distance from any of ``points`` to the polyline ``poly``."""
    poly = np.asarray(poly, dtype=float).reshape(-1, 2)
    return min(_point_polyline_m(p, poly) for p in np.asarray(points, dtype=float).reshape(-1, 2))


def back_off_route(track_xy, remaining, corridor_xy, clear_m: float,
                   spacing_m: float = 1.0) -> tuple[tuple[tuple[float, float], ...], int]:
    """A route that backs a rover off along ``track_xy`` (where it drove, oldest first, ending where
    it stands) to the first point at least ``clear_m`` from the polyline ``corridor_xy`` (else the
    farthest point of its track from it), then back the same way and on with ``remaining`` (its
    route from the waypoint it drives to); and the index of the back-off point in it."""
    track = np.asarray(track_xy, dtype=float).reshape(-1, 2)
    corridor = np.asarray(corridor_xy, dtype=float).reshape(-1, 2)
    here = track[-1]
    back = [here]
    best, best_d = 0, _point_polyline_m(here, corridor)
    for p in track[-2::-1]:
        if np.linalg.norm(p - back[-1]) < spacing_m:
            continue
        back.append(p)
        dist = _point_polyline_m(p, corridor)
        if dist > best_d:
            best, best_d = len(back) - 1, dist
        if dist >= clear_m:
            break
    out = back[:best + 1]
    route = out + out[-2::-1] + [np.asarray(w, dtype=float) for w in remaining]
    return tuple((round(float(x), 3), round(float(y), 3)) for x, y in route), best


def back_off_way(cfg: SeparationConfig, radius_m: float, other: Body, track, ahead):
    """(route, stop index, clear_m) backing a rover off along its ``track`` (its position last) out of
    ``other``'s corridor, ``ahead`` the waypoints it still had to drive; None if that gets it no farther
    from the corridor than it stands now."""
    corridor = trajectory(other, times(cfg) * (cfg.corridor_s / cfg.horizon_s), truncate=False)
    clear_m = 2 * radius_m + cfg.separation_m + cfg.release_margin_m + 0.3
    route, stop = back_off_route(track, ahead, corridor, clear_m)
    gained_m = polyline_gap_m([route[stop]], corridor) - polyline_gap_m([route[0]], corridor)
    return (route, stop, clear_m) if stop > 0 and gained_m > 0.05 else None
