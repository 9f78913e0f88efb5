"""Deconfliction: holds at waypoints so that, driven as timed, no two bodies come too close.

After the paths are shaped, every route is timed (:mod:`mtusp.timing`) and the pairs of
vehicles are checked as :mod:`mtusp.separation` does, within the tolerance window. Conflicts
are resolved by **prioritised waiting**:

1. **Priority.** The vehicle whose route takes longest goes first and never waits (waiting
   would lengthen the makespan); then the next longest, ties by plan order.
2. **Waits.** Each vehicle in turn is timed against those before it, which are fixed. At its
   earliest conflict it waits at the last waypoint before the place of the conflict, as long as
   the other needs to clear it within the window (rounded up to whole seconds: ArduPilot keeps
   a waypoint's hold time in whole seconds). If waiting there is itself in the other's way, it
   waits one waypoint earlier, and so on back to its start (a departure offset). Waits only
   add up; the vehicle is timed again after each one, until it has no conflict left.
3. **Letting through.** Waiting cannot help a vehicle that is in the other's way where it stands
   (its start on the other's route) or that must pass where the other ends (and stays): then the
   other, already fixed, waits before that place until this one is through, if that keeps it clear
   of every vehicle fixed so far (at most ``MAX_YIELDS`` times per vehicle).
4. **Reordering.** Where that does not help either, the vehicle is moved up the order, just before
   the vehicle it blocks, so that it leaves first and the other waits for it, and the whole order
   is tried again; where waiting was itself in a third vehicle's way, just before whichever of the
   two comes first (both then wait for it). At most ``2 n + 2`` orders are tried, within the deadline.
5. **What is left.** If no order resolves everything (two vehicles that swap places, each
   parked on the other's route), the order with the fewest unresolved vehicles is kept, each
   unresolved vehicle with the waits found, and the check reports the conflicts by name: the
   plan fails its check (``mtusp plan`` exits 1); routes are not changed here.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from mtusp.document import Plan, VehiclePlan
from mtusp.separation import (ClosePairs, SeparationReport, Track, Window, all_close_pairs, check_separation,
                              within)
from mtusp.timing import Motion, timed_plan, timed_route

__all__ = ["Deconfliction", "deconflict"]

log = logging.getLogger(__name__)

MARGIN_S = 0.05          # a wait clears the other's interval by this much more
MAX_WAITS = 400          # per vehicle and order (each wait pushes its times later; this is a safety bound)
MAX_YIELDS = 20          # per vehicle and order: how often a vehicle fixed before it may wait for it
ENCOUNTER_M = 3.0        # conflicts with one vehicle this far along the route from the first are one encounter


@dataclass(frozen=True)
class Deconfliction:
    """What the stage did: the timed plan with its holds, the check of it, and the makespans."""

    plan: Plan
    report: SeparationReport
    makespan_s_without: float
    makespan_s_with: float
    order: tuple[str, ...]
    orders_tried: int
    elapsed_s: float

    def stats_json(self) -> dict:
        """The plan's ``stats.deconfliction`` block."""
        return {"makespan_s_without": round(self.makespan_s_without, 3),
                "makespan_s_with": round(self.makespan_s_with, 3), "holds": self.report.holds,
                "held_s": round(self.report.held_s, 3), "least_gap_m": round(self.report.least_gap_window_m, 3),
                "tolerance": self.report.tolerance, "window_cap_s": self.report.window_cap_s,
                "order": list(self.order), "orders_tried": self.orders_tried, "seconds": round(self.elapsed_s, 3)}


@dataclass
class _Job:
    """The fixed inputs of one deconfliction."""

    routes: dict[str, VehiclePlan]
    tracks: dict[str, Track]
    motion: Motion
    radii_m: float
    separation_m: float
    window: Window
    deadline: float | None
    found: dict[tuple[str, str], ClosePairs]   # every two vehicles' close pairs in plan order (the check's reach)
    pairs: dict[tuple[str, str], ClosePairs] = field(default_factory=dict)
    # fixed vehicles' samples: plan time of entering each, and the wall-time interval [earliest, latest] of each
    spans: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)

    def pair(self, a: str, b: str) -> ClosePairs:
        if (a, b) not in self.pairs:
            reach = self.radii_m + self.separation_m
            if (a, b) in self.found:
                self.pairs[(a, b)] = within(self.found[(a, b)], reach)
            else:
                p = within(self.found[(b, a)], reach)
                self.pairs[(a, b)] = ClosePairs(p.ib, p.ia, p.dist_m)
        return self.pairs[(a, b)]

    def late(self) -> bool:
        return self.deadline is not None and time.monotonic() > self.deadline


@dataclass(frozen=True)
class _Hit:
    """The earliest conflict of a vehicle with a fixed one: its sample, when it enters there (plan time),
    and the delay that clears the whole encounter (the conflicts with that vehicle a few metres on)."""

    other: str
    sample: int
    enter_s: float
    need_s: float
    other_sample: int = 0       # the other's first sample of the encounter,
    other_need_s: float = 0.0   # and the delay that would let this vehicle through first


def _earliest(job: _Job, vp: VehiclePlan, fixed: dict[str, VehiclePlan]) -> _Hit | None:
    """The conflict of ``vp`` with any fixed vehicle that ``vp`` enters first, within the window."""
    track = job.tracks[vp.id]
    e, l = track.intervals(vp)
    we, wl = job.window.walls(e, l)
    best: _Hit | None = None
    for uid, up in fixed.items():
        pairs = job.pair(vp.id, uid)
        if not len(pairs.ia):
            continue
        if uid not in job.spans:
            enter, leave = job.tracks[uid].intervals(up)
            job.spans[uid] = (enter, *job.window.walls(enter, leave))
        eu_all, weu, wlu = job.spans[uid]
        bad = np.flatnonzero((we[pairs.ia] <= wlu[pairs.ib]) & (weu[pairs.ib] <= wl[pairs.ia]))
        if not len(bad):
            continue
        ev = e[pairs.ia[bad]]
        k = int(np.argmin(ev))
        if best is not None and ev[k] >= best.enter_s:
            continue
        near = bad[track.lo_m[pairs.ia[bad]] <= track.lo_m[pairs.ia[bad[k]]] + ENCOUNTER_M]
        need = job.window.plan_time_after(wlu[pairs.ib[near]]) - e[pairs.ia[near]]
        eu = eu_all[pairs.ib[near]]
        yield_s = job.window.plan_time_after(wl[pairs.ia[near]]) - eu
        first = int(np.argmin(eu))
        best = _Hit(uid, int(pairs.ia[bad[k]]), float(ev[k]), float(need.max()), int(pairs.ib[near][first]),
                    float(yield_s.max()))
    return best


def _wait_points(track: Track, sample: int) -> list[int]:
    """Waypoints before the conflict's piece of route, the nearest first."""
    before = np.flatnonzero(track.cum_m < track.lo_m[sample] - 1e-9)
    return [int(w) for w in before[::-1]]


def _resolve(job: _Job, vid: str, fixed: dict[str, VehiclePlan]) -> tuple[VehiclePlan, tuple[str, ...]]:
    """``vid``'s route with the waits that clear every fixed vehicle, and the vehicles it blocks (none:
    done): the one it meets, then the one in whose way it would wait for it, if any."""
    base = job.routes[vid]
    holds = np.zeros(len(base.waypoints))
    vp = timed_route(base, job.motion, None)
    yields = 0
    for _ in range(MAX_WAITS):
        hit = _earliest(job, vp, fixed)
        if hit is None:
            return vp, ()
        if job.late():
            return vp, (hit.other,)
        placed = blocked = None
        if not math.isinf(hit.need_s):  # (else the other stays there for ever, at its end: waiting cannot help)
            placed, blocked = _wait(job, base, holds, hit, fixed)
        if placed is None and yields < MAX_YIELDS:
            yields += 1
            if _let_through(job, vp, hit, fixed):
                continue               # the other waits until this one is through
            if blocked is not None and _let_through(job, blocked[1], blocked[2], fixed):
                placed = blocked[:2]   # it waits at the nearest place; the one passing there waits for it
        if placed is None:
            return vp, (hit.other,) + ((blocked[2].other,) if blocked is not None else ())
        holds, vp = placed
    last = _earliest(job, vp, fixed)
    return vp, () if last is None else (last.other,)


def _wait(job: _Job, base: VehiclePlan, holds: np.ndarray, hit: _Hit, fixed: dict[str, VehiclePlan]):
    """(holds, timed route) with the wait that clears ``hit`` at the nearest waypoint where waiting is
    not itself in someone's way (None if there is none), and (holds, route, conflict) of waiting at the
    nearest waypoint when that is in someone's way."""
    need = max(math.ceil(hit.need_s + MARGIN_S), 1)
    track = job.tracks[base.id]
    blocked = None
    for w in _wait_points(track, hit.sample):
        trial = holds.copy()
        trial[w] += need
        cand = timed_route(base, job.motion, trial)
        again = _earliest(job, cand, fixed)
        if again is None or track.lo_m[again.sample] > track.cum_m[w] + 1e-9:
            return (trial, cand), blocked
        blocked = blocked or (trial, cand, again)
    return None, blocked


def _let_through(job: _Job, vp: VehiclePlan, hit: _Hit, fixed: dict[str, VehiclePlan]) -> bool:
    """The fixed vehicle of ``hit`` waits (before the encounter) until ``vp`` has passed, if that keeps it
    clear of every other vehicle fixed so far; True if it now does."""
    uid = hit.other
    if math.isinf(hit.other_need_s):
        return False
    up = fixed[uid]
    base = job.routes[uid]
    holds = np.asarray(up.holds_s if up.holds_s is not None else np.zeros(len(base.waypoints)), dtype=float)
    others = {k: v for k, v in fixed.items() if k != uid}
    need = max(math.ceil(hit.other_need_s + MARGIN_S), 1)
    for w in _wait_points(job.tracks[uid], hit.other_sample):
        trial = holds.copy()
        trial[w] += need
        cand = timed_route(base, job.motion, trial)
        if _earliest(job, cand, others) is None:
            fixed[uid] = cand
            job.spans.pop(uid, None)
            return True
    return False


def _pass(job: _Job, order: list[str]) -> tuple[dict[str, VehiclePlan], list[tuple[str, tuple[str, ...]]]]:
    """One order: each vehicle resolved against those before it; the unresolved ones with the vehicles
    they block (:func:`_resolve`)."""
    fixed: dict[str, VehiclePlan] = {}
    failures = []
    job.spans.clear()
    for vid in order:
        vp, blocks = _resolve(job, vid, fixed)
        fixed[vid] = vp
        if blocks:
            failures.append((vid, blocks))
    return fixed, failures


def deconflict(plan: Plan, separation_m: float, *, window: Window = Window(),
               deadline: float | None = None, baseline_s: float | None = None) -> Deconfliction:
    """``plan`` timed, with the holds that keep ``separation_m`` between bodies within the tolerance
    ``window`` (see the module's text); ``deadline`` (a ``time.monotonic()`` value) bounds the search;
    ``baseline_s`` is the makespan reported as without deconfliction (default: ``plan``'s, timed)."""
    t0 = time.monotonic()
    timed = timed_plan(plan, separation_m=separation_m)
    without = float(timed.makespan_s or 0.0) if baseline_s is None else float(baseline_s)
    tracks = {vp.id: Track.of(vp.waypoints) for vp in plan.vehicles}
    found = all_close_pairs(plan, tracks, float(separation_m))
    job = _Job(routes={vp.id: vp for vp in plan.vehicles}, tracks=tracks, motion=Motion.of(plan.vehicle),
               radii_m=2 * plan.vehicle.robot_radius_m, separation_m=float(separation_m),
               window=window, deadline=deadline, found=found)
    order = [vp.id for vp in sorted(timed.vehicles, key=lambda v: -(v.finish_s or 0.0))]
    tried: set[tuple[str, ...]] = set()
    best: tuple[int, float, list[str], dict[str, VehiclePlan], list[tuple[str, tuple[str, ...]]]] | None = None
    while len(tried) < 2 * len(order) + 2:
        tried.add(tuple(order))
        fixed, failures = _pass(job, order)
        span = max(v.finish_s or 0.0 for v in fixed.values())
        if best is None or (len(failures), span) < (best[0], best[1]):
            best = (len(failures), span, list(order), fixed, failures)
        if not failures or job.late():
            break
        vid, blocks = failures[0]
        order.remove(vid)
        # it leaves first; the one it blocked waits for it, and so does the one in whose way it would have
        # waited (moved before the earlier of the two: that one, resolved after it, can wait for it)
        order.insert(min(order.index(b) for b in blocks), vid)
        if tuple(order) in tried:
            break
    _, _, order, fixed, failures = best
    out = dataclasses.replace(timed, vehicles=tuple(fixed[vp.id] for vp in plan.vehicles))
    holds = [h for vp in out.vehicles for h in (vp.holds_s or ()) if h > 0]
    if failures and job.late():
        why = (f"stopped at the planning budget's end with {len(failures)} vehicles not yet clear of the "
               f"others (give more --seconds)",)
    else:
        why = tuple(f"{v} is in {b[0]}'s way (a start or an end on the other's route) and no order of departure "
                    f"resolved it" for v, b in failures)
    report = check_separation(out, window=window, tracks=job.tracks, holds=len(holds),
                              held_s=float(sum(holds)), unresolved=why, pairs=found)
    for line in why:
        log.warning("deconfliction: %s", line)
    return Deconfliction(out, report, without, float(out.makespan_s or 0.0), tuple(order), len(tried),
                         time.monotonic() - t0)
