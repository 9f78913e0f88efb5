"""The separation check: driven as timed, no two vehicles' bodies come closer than the separation.

A body is a disc of the plan's ``vehicle.robot_radius_m`` around the vehicle's position at
:func:`mtusp.timing.position_at`; the gap between two bodies is their centres' distance less
both radii. A plan keeps its ``separation_m`` when no gap is ever below it, and that within a
**tolerance window** (:class:`Window`): each vehicle may run its timing up to ``tolerance``
(20 %) fast or slow, by at most ``cap_s`` (20 s) in all: plan time t comes at a wall time
between max(t / (1 + tol), t - cap) and min(t / (1 - tol), t + cap). So a place a vehicle
occupies over plan times [e, l] may be occupied over the wall times from the earliest of e to
the latest of l, and two places conflict when they are closer than the separation and those
wall-time intervals meet. With tolerance 0 that is the plan's own timing. The cap keeps the
window of a long mission (Berlin's 20-minute routes: +-4 minutes at 20 %) to what planned
waits can sensibly absorb; drift beyond it is the fleet's live separation's to catch.

How it is computed (:class:`Track`, :class:`ClosePairs`): each route is sampled along its
length every ``SAMPLE_M`` (10 cm) and at every waypoint; a sample stands for the piece of
route within half a spacing of it, and its interval is the plan-time span of that piece
(a waypoint's includes the stay there: hold, and for the last waypoint for ever). The pairs
of samples of two routes within reach are found once on a hash grid (positions do not depend
on the timing), so a new timing (the deconfliction's holds) costs one pass over those pairs.
Positions between samples are at most half a spacing from one, so a gap is known to 10 cm.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from mtusp.document import Plan, VehiclePlan
from mtusp.drivable import DrivenVerificationReport, add_to_summary
from mtusp.timing import departures_s
from mtusp.visibility import VerificationReport

__all__ = ["DEFAULT_SEPARATION_M", "SAMPLE_M", "TOLERANCE", "REACH_M", "Track", "ClosePairs", "Conflict", "SeparationReport",
           "check_separation", "close_pairs", "all_close_pairs", "within", "Window", "WINDOW_CAP_S", "SeparatedVerificationReport", "with_separation"]

DEFAULT_SEPARATION_M = 0.3   # mtusp plan --separation, a scenario's [vehicle] separation_m
SAMPLE_M = 0.1
TOLERANCE = 0.2
WINDOW_CAP_S = 20.0
REACH_M = 0.5   # gaps are measured up to this far beyond the separation (the least gap is capped there)


@dataclass(frozen=True)
class Window:
    """When plan time t may come on the wall clock: up to ``tolerance`` early or late, at most ``cap_s``."""

    tolerance: float = TOLERANCE
    cap_s: float = WINDOW_CAP_S

    def __post_init__(self) -> None:
        if not 0.0 <= self.tolerance < 1.0:
            raise ValueError(f"tolerance {self.tolerance!r} must be in [0, 1)")
        if not self.cap_s >= 0:
            raise ValueError(f"window cap {self.cap_s!r} s must be >= 0")

    def earliest(self, t_s):
        return np.maximum(np.asarray(t_s) / (1 + self.tolerance), np.asarray(t_s) - self.cap_s)

    def latest(self, t_s):
        return np.minimum(np.asarray(t_s) / (1 - self.tolerance), np.asarray(t_s) + self.cap_s)

    def plan_time_after(self, wall_s):
        """The plan time whose earliest wall time is ``wall_s`` (the inverse of :meth:`earliest`)."""
        return np.minimum(np.asarray(wall_s) * (1 + self.tolerance), np.asarray(wall_s) + self.cap_s)

    def walls(self, enter_s: np.ndarray, leave_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plan-time intervals [enter, leave] as the wall-time intervals they may take."""
        return self.earliest(enter_s), self.latest(leave_s)


@dataclass(frozen=True, eq=False)
class _Ends:
    """Where the ends of the samples' pieces lie on the route: at waypoint ``at`` (-1: not at one), else
    on leg ``leg`` at fraction ``frac`` of it."""

    at: np.ndarray
    leg: np.ndarray
    frac: np.ndarray

    @staticmethod
    def of(s: np.ndarray, cum: np.ndarray, first: bool) -> "_Ends":
        if len(cum) == 1:
            zeros = np.zeros(len(s), dtype=np.int64)
            return _Ends(zeros, zeros, np.zeros(len(s)))
        if first:   # the first waypoint at that arc length (arriving), else the leg that ends past it
            i = np.searchsorted(cum, s, side="left")
            at = (i < len(cum)) & (cum[np.minimum(i, len(cum) - 1)] == s)
            leg = np.clip(i - 1, 0, len(cum) - 2)
        else:       # the last waypoint there (leaving), else the leg that starts before it
            i = np.searchsorted(cum, s, side="right") - 1
            at = cum[i] == s
            leg = np.clip(i, 0, len(cum) - 2)
        length = cum[leg + 1] - cum[leg]
        frac = np.where(length > 0, (s - cum[leg]) / np.where(length > 0, length, 1.0), 0.0)
        return _Ends(np.where(at, np.minimum(i, len(cum) - 1), -1), leg, frac)

    def times(self, arr: np.ndarray, dep: np.ndarray, at_waypoint: np.ndarray) -> np.ndarray:
        """Plan time at each end: ``at_waypoint`` there (arrival or departure), else along its leg."""
        if len(arr) == 1:
            return at_waypoint[np.zeros(len(self.at), dtype=np.int64)]
        along = dep[self.leg] + self.frac * (arr[self.leg + 1] - dep[self.leg])
        return np.where(self.at >= 0, at_waypoint[np.maximum(self.at, 0)], along)


@dataclass(frozen=True, eq=False)
class Track:
    """One route sampled along its length: positions, each sample's piece [lo, hi] of arc length,
    and the arc length of each waypoint."""

    xy: np.ndarray
    lo_m: np.ndarray
    hi_m: np.ndarray
    cum_m: np.ndarray
    lo_ends: _Ends | None = None
    hi_ends: _Ends | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo_ends", _Ends.of(self.lo_m, self.cum_m, True))
        object.__setattr__(self, "hi_ends", _Ends.of(self.hi_m, self.cum_m, False))

    @staticmethod
    def of(waypoints: np.ndarray, spacing_m: float = SAMPLE_M) -> "Track":
        wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        seg = np.hypot(*np.diff(wps, axis=0).T) if len(wps) > 1 else np.zeros(0)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        arcs = [cum[:1]]
        for k, length in enumerate(seg):
            pieces = max(int(math.ceil(length / spacing_m)), 1)
            arcs.append(cum[k] + length * np.arange(1, pieces + 1) / pieces)
        s = np.concatenate(arcs)
        xy = np.stack([np.interp(s, cum, wps[:, 0]), np.interp(s, cum, wps[:, 1])], axis=1) if len(wps) > 1 \
            else wps.copy()
        half = spacing_m / 2
        return Track(xy, np.maximum(s - half, 0.0), np.minimum(s + half, cum[-1]), cum)

    def intervals(self, vp: VehiclePlan) -> tuple[np.ndarray, np.ndarray]:
        """Plan-time span [enter, leave] of each sample's piece under ``vp``'s timing."""
        arr = np.asarray(vp.times_s, dtype=float)
        dep = departures_s(vp)
        dep_last = dep.copy()
        dep_last[-1] = math.inf   # it stays at its end for ever
        return self.lo_ends.times(arr, dep, arr), self.hi_ends.times(arr, dep, dep_last)


@dataclass(frozen=True, eq=False)
class ClosePairs:
    """The sample pairs (ia of track a, ib of track b) whose centres are less than ``reach_m`` apart."""

    ia: np.ndarray
    ib: np.ndarray
    dist_m: np.ndarray


def close_pairs(a: Track, b: Track, reach_m: float) -> ClosePairs:
    """Every pair of samples closer than ``reach_m``, on a hash grid of that cell size."""
    empty = ClosePairs(np.zeros(0, int), np.zeros(0, int), np.zeros(0))
    # only the samples of each inside the other's bounding box (grown by the reach) can pair
    in_a = np.flatnonzero(((a.xy >= b.xy.min(0) - reach_m) & (a.xy <= b.xy.max(0) + reach_m)).all(axis=1))
    in_b = np.flatnonzero(((b.xy >= a.xy.min(0) - reach_m) & (b.xy <= a.xy.max(0) + reach_m)).all(axis=1))
    if not len(in_a) or not len(in_b):
        return empty
    xa, xb = a.xy[in_a], b.xy[in_b]
    lo = np.minimum(xa.min(axis=0), xb.min(axis=0))
    ca = np.floor((xa - lo) / reach_m).astype(np.int64)
    cb = np.floor((xb - lo) / reach_m).astype(np.int64)
    width = int(max(ca[:, 1].max(), cb[:, 1].max())) + 3
    key_b = (cb[:, 0] + 1) * width + cb[:, 1] + 1
    order = np.argsort(key_b, kind="stable")
    sorted_b = key_b[order]
    parts_a, parts_b = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            key_a = (ca[:, 0] + 1 + dx) * width + ca[:, 1] + 1 + dy
            left = np.searchsorted(sorted_b, key_a, side="left")
            right = np.searchsorted(sorted_b, key_a, side="right")
            count = right - left
            if not count.any():
                continue
            ia = np.repeat(np.arange(len(key_a)), count)
            starts = np.repeat(left - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
            ib = order[starts + np.arange(len(ia))]
            parts_a.append(ia)
            parts_b.append(ib)
    if not parts_a:
        return empty
    ia, ib = in_a[np.concatenate(parts_a)], in_b[np.concatenate(parts_b)]
    d = np.hypot(*(a.xy[ia] - b.xy[ib]).T)
    keep = d < reach_m
    return ClosePairs(ia[keep], ib[keep], d[keep])


def within(pairs: ClosePairs, reach_m: float) -> ClosePairs:
    """The pairs closer than ``reach_m`` (a smaller reach than they were found for)."""
    keep = pairs.dist_m < reach_m
    return ClosePairs(pairs.ia[keep], pairs.ib[keep], pairs.dist_m[keep])


def all_close_pairs(plan: Plan, tracks: dict[str, Track], separation_m: float) -> dict[tuple[str, str], ClosePairs]:
    """The close pairs of every two vehicles (in plan order) within the reach the check measures gaps to."""
    reach = 2 * plan.vehicle.robot_radius_m + separation_m + REACH_M
    ids = [vp.id for vp in plan.vehicles]
    return {(a, b): close_pairs(tracks[a], tracks[b], reach) for i, a in enumerate(ids) for b in ids[i + 1:]}


@dataclass(frozen=True)
class Conflict:
    """Two bodies closer than the separation: where (midpoint of the centres), at what plan time
    of vehicle ``a``, and the gap."""

    a: str
    b: str
    t_s: float
    x: float
    y: float
    gap_m: float

    def to_json(self) -> dict:
        return {"vehicles": [self.a, self.b], "t_s": round(self.t_s, 3), "at": [round(self.x, 3), round(self.y, 3)],
                "gap_m": round(self.gap_m, 3)}

    def describe(self) -> str:
        return f"{self.a} and {self.b} {self.gap_m:.2f} m apart at {self.t_s:.1f} s ({self.x:.1f}, {self.y:.1f})"


@dataclass(frozen=True)
class SeparationReport:
    """The check's verdict: ``ok`` when no gap within the tolerance window is below ``separation_m``."""

    separation_m: float
    tolerance: float
    window_cap_s: float
    least_gap_m: float          # as timed (capped at separation + REACH_M)
    least_gap_window_m: float   # within the tolerance window (capped likewise)
    conflicts: tuple[Conflict, ...] = ()   # the worst conflict of each pair of vehicles, within the window
    holds: int = 0
    held_s: float = 0.0
    unresolved: tuple[str, ...] = field(default=())   # why the deconfliction could not resolve a pair

    @property
    def ok(self) -> bool:
        return not self.conflicts

    def summary(self) -> str:
        tol = f"{100 * self.tolerance:.0f} % (at most {self.window_cap_s:g} s)"
        held = f", {self.holds} holds {self.held_s:.0f} s" if self.holds else ", no holds"
        if self.ok:
            return (f"separation {self.separation_m:g} m kept (least gap {self.least_gap_m:.2f} m as timed, "
                    f"{self.least_gap_window_m:.2f} m within +-{tol}){held}")
        worst = min(self.conflicts, key=lambda c: c.gap_m)
        return (f"SEPARATION {self.separation_m:g} m NOT KEPT within +-{tol}: {len(self.conflicts)} pairs, worst "
                f"{worst.describe()}{held}")

    def to_json(self) -> dict:
        out = {"ok": self.ok, "separation_m": self.separation_m, "tolerance": self.tolerance,
               "window_cap_s": self.window_cap_s,
               "least_gap_m": round(self.least_gap_m, 3), "least_gap_window_m": round(self.least_gap_window_m, 3),
               "conflicts": [c.to_json() for c in self.conflicts], "holds": self.holds,
               "held_s": round(self.held_s, 3)}
        if self.unresolved:
            out["unresolved"] = list(self.unresolved)
        return out


@dataclass(frozen=True)
class PairVerdict:
    """One pair of vehicles under one timing: the least gaps and, within the window, the worst conflict."""

    least_gap_m: float
    least_gap_window_m: float
    worst: Conflict | None


def judge_pair(pairs: ClosePairs, ta: Track, tb: Track, va: VehiclePlan, vb: VehiclePlan, radii_m: float,
               separation_m: float, window: Window, cap_m: float) -> PairVerdict:
    """The least gaps of vehicles ``va`` and ``vb`` (as timed, within the window) and their worst conflict."""
    if not len(pairs.ia):
        return PairVerdict(cap_m, cap_m, None)
    ea, la = ta.intervals(va)
    eb, lb = tb.intervals(vb)
    ea, la, eb, lb = ea[pairs.ia], la[pairs.ia], eb[pairs.ib], lb[pairs.ib]
    gap = pairs.dist_m - radii_m
    timed = (ea <= lb) & (eb <= la)
    (wea, wla), (web, wlb) = window.walls(ea, la), window.walls(eb, lb)
    within = (wea <= wlb) & (web <= wla)
    least = float(min(gap[timed].min(initial=cap_m), cap_m))
    least_w = float(min(gap[within].min(initial=cap_m), cap_m))
    bad = np.flatnonzero(within & (gap < separation_m))
    worst = None
    if len(bad):
        j = int(bad[np.argmin(gap[bad])])
        x, y = (ta.xy[pairs.ia[j]] + tb.xy[pairs.ib[j]]) / 2
        worst = Conflict(va.id, vb.id, float(ea[j]), float(x), float(y), float(gap[j]))
    return PairVerdict(least, least_w, worst)


def check_separation(plan: Plan, *, separation_m: float | None = None, window: Window = Window(),
                     tracks: dict[str, Track] | None = None, holds: int = 0, held_s: float = 0.0,
                     unresolved: tuple[str, ...] = (),
                     pairs: dict[tuple[str, str], ClosePairs] | None = None) -> SeparationReport:
    """Check the timed ``plan`` for ``separation_m`` (default the plan's) within the tolerance ``window``."""
    sep = plan.separation_m if separation_m is None else float(separation_m)
    if sep is None:
        raise ValueError("no separation to check: the plan has no separation_m and none was given")
    radii = 2 * plan.vehicle.robot_radius_m
    cap = sep + REACH_M
    tracks = tracks or {vp.id: Track.of(vp.waypoints) for vp in plan.vehicles}
    pairs = pairs or all_close_pairs(plan, tracks, sep)
    least = least_w = cap
    conflicts = []
    vps = plan.vehicles
    for i in range(len(vps)):
        for j in range(i + 1, len(vps)):
            ta, tb = tracks[vps[i].id], tracks[vps[j].id]
            verdict = judge_pair(pairs[(vps[i].id, vps[j].id)], ta, tb, vps[i], vps[j], radii, sep, window, cap)
            least, least_w = min(least, verdict.least_gap_m), min(least_w, verdict.least_gap_window_m)
            if verdict.worst is not None:
                conflicts.append(verdict.worst)
    return SeparationReport(sep, window.tolerance, window.cap_s, least, least_w, tuple(conflicts), holds, held_s,
                            unresolved)


@dataclass(frozen=True)
class SeparatedVerificationReport(DrivenVerificationReport):
    """The plan's check with the separation check: ``ok`` needs it too."""

    separation: SeparationReport | None = None

    @property
    def ok(self) -> bool:
        return super().ok and (self.separation is None or self.separation.ok)

    def summary(self) -> str:
        return add_to_summary(super().summary(), None if self.separation is None else self.separation.summary(),
                              self.ok)

    def to_json(self) -> dict:
        out = super().to_json()
        if self.separation is not None:
            out["separation"] = self.separation.to_json()
        return out


def with_separation(report: VerificationReport, separation: SeparationReport | None) -> VerificationReport:
    """``report`` (coverage, segments, driven path) joined with the separation check (None: unchanged)."""
    if separation is None:
        return report
    base = {f.name: getattr(report, f.name) for f in dataclasses.fields(report)}
    base.setdefault("driven", None)
    return SeparatedVerificationReport(**base, separation=separation)
