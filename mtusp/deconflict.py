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
3. **Reordering.** Waiting cannot help a vehicle that is in the other's way where it stands (its
   start on the other's route, or the other's end on its route): then it is moved up the order,
   just before the vehicle it blocks, so that it leaves first and the other waits for it, and the
   whole order is tried again. At most ``2 n + 2`` orders are tried, within the deadline.
4. **What is left.** If no order resolves everything (two vehicles that swap places, each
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
    spans: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # fixed vehicles' wall intervals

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
            job.spans[uid] = job.window.walls(*job.tracks[uid].intervals(up))
        weu, wlu = job.spans[uid]
        bad = np.flatnonzero((we[pairs.ia] <= wlu[pairs.ib]) & (weu[pairs.ib] <= wl[pairs.ia]))
        if not len(bad):
            continue
        ev = e[pairs.ia[bad]]
        k = int(np.argmin(ev))
        if best is not None and ev[k] >= best.enter_s:
            continue
        near = track.lo_m[pairs.ia[bad]] <= track.lo_m[pairs.ia[bad[k]]] + ENCOUNTER_M
        need = job.window.plan_time_after(wlu[pairs.ib[bad[near]]]) - ev[near]
        best = _Hit(uid, int(pairs.ia[bad[k]]), float(ev[k]), float(need.max()))
    return best


def _wait_points(track: Track, sample: int) -> list[int]:
    """Waypoints before the conflict's piece of route, the nearest first."""
    before = np.flatnonzero(track.cum_m < track.lo_m[sample] - 1e-9)
    return [int(w) for w in before[::-1]]


def _resolve(job: _Job, vid: str, fixed: dict[str, VehiclePlan]) -> tuple[VehiclePlan, str | None]:
    """``vid``'s route with the waits that clear every fixed vehicle, and the vehicle it blocks (None: done)."""
    base = job.routes[vid]
    holds = np.zeros(len(base.waypoints))
    vp = timed_route(base, job.motion, None)
    for _ in range(MAX_WAITS):
        hit = _earliest(job, vp, fixed)
        if hit is None:
            return vp, None
        if math.isinf(hit.need_s) or job.late():
            return vp, hit.other  # the other stays there for ever (its end): waiting cannot help
        need = max(math.ceil(hit.need_s + MARGIN_S), 1)
        placed = None
        for w in _wait_points(job.tracks[vid], hit.sample):
            trial = holds.copy()
            trial[w] += need
            cand = timed_route(base, job.motion, trial)
            again = _earliest(job, cand, fixed)
            if again is None or job.tracks[vid].lo_m[again.sample] > job.tracks[vid].cum_m[w] + 1e-9:
                placed = (trial, cand)
                break
        if placed is None:
            return vp, hit.other  # in the other's way wherever it could wait
        holds, vp = placed
    return vp, None


def _pass(job: _Job, order: list[str]) -> tuple[dict[str, VehiclePlan], list[tuple[str, str]]]:
    """One order: each vehicle resolved against those before it; the unresolved (vehicle, blocker) pairs."""
    fixed: dict[str, VehiclePlan] = {}
    failures = []
    job.spans.clear()
    for vid in order:
        vp, blocker = _resolve(job, vid, fixed)
        fixed[vid] = vp
        if blocker is not None:
            failures.append((vid, blocker))
    return fixed, failures


def deconflict(plan: Plan, separation_m: float, *, window: Window = Window(),
               deadline: float | None = None) -> Deconfliction:
    """``plan`` timed, with the holds that keep ``separation_m`` between bodies within the tolerance
    ``window`` (see the module's text); ``deadline`` (a ``time.monotonic()`` value) bounds the search."""
    t0 = time.monotonic()
    timed = timed_plan(plan, separation_m=separation_m)
    without = float(timed.makespan_s or 0.0)
    tracks = {vp.id: Track.of(vp.waypoints) for vp in plan.vehicles}
    found = all_close_pairs(plan, tracks, float(separation_m))
    job = _Job(routes={vp.id: vp for vp in plan.vehicles}, tracks=tracks, motion=Motion.of(plan.vehicle),
               radii_m=2 * plan.vehicle.robot_radius_m, separation_m=float(separation_m),
               window=window, deadline=deadline, found=found)
    order = [vp.id for vp in sorted(timed.vehicles, key=lambda v: -(v.finish_s or 0.0))]
    tried: set[tuple[str, ...]] = set()
    best: tuple[int, float, list[str], dict[str, VehiclePlan], list[tuple[str, str]]] | None = None
    while len(tried) < 2 * len(order) + 2:
        tried.add(tuple(order))
        fixed, failures = _pass(job, order)
        span = max(v.finish_s or 0.0 for v in fixed.values())
        if best is None or (len(failures), span) < (best[0], best[1]):
            best = (len(failures), span, list(order), fixed, failures)
        if not failures or job.late():
            break
        vid, blocker = failures[0]
        order.remove(vid)
        order.insert(order.index(blocker), vid)  # it leaves first; the one it blocked waits for it
        if tuple(order) in tried:
            break
    _, _, order, fixed, failures = best
    out = dataclasses.replace(timed, vehicles=tuple(fixed[vp.id] for vp in plan.vehicles))
    holds = [h for vp in out.vehicles for h in (vp.holds_s or ()) if h > 0]
    if failures and job.late():
        why = (f"stopped at the planning budget's end with {len(failures)} vehicles not yet clear of the "
               f"others (give more --seconds)",)
    else:
        why = tuple(f"{v} is in {b}'s way (a start or an end on the other's route) and no order of departure "
                    f"resolved it" for v, b in failures)
    report = check_separation(out, window=window, tracks=job.tracks, holds=len(holds),
                              held_s=float(sum(holds)), unresolved=why, pairs=found)
    for line in why:
        log.warning("deconfliction: %s", line)
    return Deconfliction(out, report, without, float(out.makespan_s or 0.0), tuple(order), len(tried),
                         time.monotonic() - t0)
