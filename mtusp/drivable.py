"""Paths a real rover can drive, and the check of what it will drive.

:func:`shape_path` turns a vehicle's taut polyline into the path its
:class:`~mtusp.vehicle.VehicleModel` drives: for a skid-steered rover straight
legs kept ``clearance_m`` off obstacles where there is room (:mod:`mtusp.skid`),
turning in place at the vertices; for a car-like rover, on top of that, a forward
path of curvature at most ``1 / turn_radius_m`` written as dense waypoints
(:mod:`mtusp.car`). Surveillance points are kept exactly, so coverage is unchanged.

:func:`check_driven` checks the waypoints as driven: every chord free on the planning
grid (the free space of the robot's centre, i.e. the map inflated by the robot
radius, judged by the conservative rule of :mod:`mtusp.visibility`), the clearance
kept, and for a car the curvature measured on the waypoints themselves (turning
angle at a vertex over the mean length of its two chords).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from mtusp.area import Area
from mtusp.car import car_path
from mtusp.skid import clear_path
from mtusp.swept import Clearance, chords_free, padded_blocked
from mtusp.variants import Steering
from mtusp.vehicle import VehicleModel
from mtusp.visibility import VerificationReport

log = logging.getLogger(__name__)

CURVATURE_TOLERANCE = 1e-6   # relative


@dataclass(frozen=True)
class DrivenPath:
    """One vehicle's drivable waypoints, its surveillance indices into them, and its undrivable legs."""

    waypoints: np.ndarray
    surveillance: tuple[int, ...]
    undrivable: tuple[tuple[int, int], ...] = ()   # (from, to) waypoint indices of straight legs a car cannot drive
    reverse: tuple[int, ...] = ()                  # waypoints a car reaches driving backwards


def waypoint_spacing_m(vehicle: VehicleModel) -> float:
    """Largest distance between consecutive car waypoints along arcs: half the turning radius, at most 0.5 m."""
    if vehicle.steering != Steering.CAR:
        return math.inf
    return min(0.5, 0.5 * float(vehicle.turn_radius_m))


def recommended_wp_radius_m(vehicle: VehicleModel, waypoints: np.ndarray | None = None) -> float:
    """The WP_RADIUS the upload sets for these waypoints (metres): :func:`mtusp.vehicle.waypoint_radius_m`
    of the shortest leg, the one rule the upload applies too."""
    from mtusp.vehicle import waypoint_radius_m

    shortest = None
    if waypoints is not None and len(waypoints) > 1:
        legs = np.hypot(*np.diff(np.asarray(waypoints, dtype=float), axis=0).T)
        legs = legs[legs > 1e-9]
        if len(legs):
            shortest = float(legs.min())
    return waypoint_radius_m(vehicle, shortest)


def shape_path(area: Area, waypoints: np.ndarray, surveillance: tuple[int, ...], vehicle: VehicleModel,
               retry: bool = True) -> DrivenPath:
    """The path ``vehicle`` drives instead of the taut polyline ``waypoints`` (map frame, metres).

    ``area`` is the planning grid the polyline was made on (the free space of
    the robot's centre). Surveillance points stay at their positions and order.
    ``retry`` False: a car's undrivable legs are not tried again with more places to reverse.
    """
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    surveillance = tuple(int(i) for i in surveillance)
    if any(not 0 <= i < len(wps) for i in surveillance):
        raise ValueError(f"surveillance index out of range 0..{len(wps) - 1}: {surveillance}")
    skid_wps, skid_marks = clear_path(area, wps, surveillance, vehicle.clearance_m,
                                      split_legs=vehicle.steering == Steering.SKID)
    if vehicle.steering == Steering.SKID or len(skid_wps) < 2:
        return DrivenPath(_as_written(skid_wps, wps, surveillance, skid_marks), skid_marks)
    # The car goes through the taut polyline's corners (their clearance pushed out where there
    # is room), not the skid path's extra vertices: it keeps clearance by its own choice of arcs.
    # A corner pushed onto the point before it is one key point (a piece of no length has no heading).
    same = np.flatnonzero(np.hypot(*np.diff(skid_wps, axis=0).T) < 1e-6) + 1   # (as written: micrometres)
    if len(same):
        keep = np.ones(len(skid_wps), dtype=bool)
        keep[same] = False
        skid_marks = tuple(int(i) for i in (np.cumsum(keep) - 1)[list(skid_marks)])
        skid_wps = skid_wps[keep]
    car = car_path(area, skid_wps, skid_marks, turn_radius_m=float(vehicle.turn_radius_m),
                   clearance_m=vehicle.clearance_m, step_m=waypoint_spacing_m(vehicle),
                   reverse_ok=vehicle.can_reverse, retry=retry)
    if car.undrivable:
        log.info("%d legs cannot be driven by a car with turning radius %.2f m", len(car.undrivable),
                 vehicle.turn_radius_m)
    return DrivenPath(_as_written(car.waypoints, wps, surveillance, car.surveillance), car.surveillance,
                      car.undrivable, car.reverse)


def _as_written(new: np.ndarray, old: np.ndarray, marks_old, marks_new) -> np.ndarray:
    """New waypoints rounded as the plan file writes them (micrometres), viewpoints exactly as they were."""
    out = np.round(np.asarray(new, dtype=float), 6)
    out[list(marks_new)] = old[list(marks_old)]
    out[0] = old[0]
    if len(out) > 1 and len(old) > 1:
        out[-1] = old[-1]
    return out


@dataclass(frozen=True)
class Violation:
    """Where a check failed worst: the vehicle, the waypoint index, the point (map frame), and the amount."""

    vehicle: str
    index: int
    x: float
    y: float
    value: float

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "index": self.index, "x": round(self.x, 4), "y": round(self.y, 4),
                "value": round(self.value, 6)}


@dataclass(frozen=True)
class DrivenReport:
    """The check of the paths as driven by ``vehicle``.

    ``blocked_chords``: chords that touch a blocked cell (the swept disc leaves free
    space); ``worst_blocked``: the one reaching deepest into obstacles (value: depth
    in metres). ``curvature_violations``: car vertices turning sharper than
    1 / turn_radius_m; ``worst_curvature`` (value: curvature in 1/m).
    ``undrivable``: legs the car planner could not shape (vehicle, from, to).
    ``short_of_clearance``: chords closer than clearance_m to an obstacle (where
    the free space is narrower, or at a surveillance point next to a wall; not a
    failure); ``min_clearance`` (value: metres).
    """

    vehicle: VehicleModel
    chords: int
    blocked_chords: int
    curvature_violations: int
    short_of_clearance: int
    undrivable: tuple[tuple[str, int, int], ...] = ()
    worst_blocked: Violation | None = None
    worst_curvature: Violation | None = None
    min_clearance: Violation | None = None
    wp_radius_m: float = 0.5
    max_curvature_per_m: float = 0.0
    details: dict = field(default_factory=dict, compare=False)

    @property
    def ok(self) -> bool:
        return self.blocked_chords == 0 and self.curvature_violations == 0 and not self.undrivable

    def summary(self) -> str:
        v = self.vehicle
        what = f"{v.steering}" + (f", turning radius {v.turn_radius_m:g} m" if v.steering == Steering.CAR else "")
        parts = [f"driven path ({what}): {self.chords} legs"]
        if self.blocked_chords:
            w = self.worst_blocked
            parts.append(f"{self.blocked_chords} leave free space (worst {w.vehicle} waypoint {w.index} at "
                         f"({w.x:.2f}, {w.y:.2f}), {w.value:.2f} m deep)")
        if self.curvature_violations:
            w = self.worst_curvature
            parts.append(f"{self.curvature_violations} turns too sharp (worst {w.vehicle} waypoint {w.index}: "
                         f"radius {1 / w.value:.2f} m)")
        if self.undrivable:
            parts.append(f"{len(self.undrivable)} legs not drivable by this car ("
                         + ", ".join(f"{vid} {a}-{b}" for vid, a, b in self.undrivable[:5])
                         + (", ..." if len(self.undrivable) > 5 else "") + ")")
        if self.min_clearance is not None and v.clearance_m > 0:
            parts.append(f"clearance {v.clearance_m:g} m kept on {self.chords - self.short_of_clearance} legs, "
                         f"least {self.min_clearance.value:.2f} m")
        return ", ".join(parts) + ("; drivable" if self.ok else "; NOT DRIVABLE")

    def to_json(self) -> dict:
        return {"ok": self.ok, "vehicle": self.vehicle.to_json(), "chords": self.chords,
                "blocked_chords": self.blocked_chords, "curvature_violations": self.curvature_violations,
                "short_of_clearance": self.short_of_clearance,
                "undrivable": [list(u) for u in self.undrivable],
                "worst_blocked": None if self.worst_blocked is None else self.worst_blocked.to_json(),
                "worst_curvature": None if self.worst_curvature is None else self.worst_curvature.to_json(),
                "min_clearance": None if self.min_clearance is None else self.min_clearance.to_json(),
                "max_curvature_per_m": round(self.max_curvature_per_m, 6),
                "wp_radius_m": self.wp_radius_m}


def curvature_per_m(waypoints: np.ndarray, reverse: tuple[int, ...] = ()) -> np.ndarray:
    """At each interior waypoint: the turn of the car's heading (radians) over the mean length of its two
    chords (1/m). A chord into a waypoint of ``reverse`` is driven backwards: the car's heading is
    the chord's direction + pi there, so a clean change of direction (a cusp) turns by nothing."""
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(wps) < 3:
        return np.zeros(0)
    d = np.diff(wps, axis=0)
    lens = np.hypot(d[:, 0], d[:, 1])
    ang = np.arctan2(d[:, 1], d[:, 0])
    if len(reverse):
        ang[np.asarray(reverse, dtype=np.int64) - 1] += np.pi
    turn = np.abs(np.angle(np.exp(1j * (ang[1:] - ang[:-1]))))
    mean = 0.5 * (lens[1:] + lens[:-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(mean > 0, turn / mean, np.where(turn > 0, np.inf, 0.0))
    return k


def check_driven(area: Area, paths: dict[str, np.ndarray], vehicle: VehicleModel,
                 undrivable: dict[str, tuple[tuple[int, int], ...]] | None = None,
                 reverse: dict[str, tuple[int, ...]] | None = None) -> DrivenReport:
    """Check ``paths`` (id -> waypoints, map frame) as ``vehicle`` drives them on the planning grid ``area``.

    Skid: every leg free (turning in place at a waypoint sweeps only the disc there,
    in free space when its legs are). Car: every leg free and no vertex turning
    sharper than 1 / turn_radius_m, the heading taken backwards on the legs into the
    waypoints of ``reverse`` (id -> indices; refused for a vehicle that cannot reverse).
    ``undrivable`` (from :func:`shape_path`) is carried into the report.
    """
    reverse = {vid: tuple(r) for vid, r in (reverse or {}).items() if len(r)}
    if reverse and (vehicle.steering != Steering.CAR or not vehicle.can_reverse):   # backward legs it cannot drive
        undrivable = dict(undrivable or {})
        for vid, rev in reverse.items():
            undrivable[vid] = tuple(undrivable.get(vid, ())) + tuple((i - 1, i) for i in rev)
        reverse = {}
    blocked = padded_blocked(area.free)
    c_cells = vehicle.clearance_m / area.resolution
    cl = Clearance(area.free, max(c_cells, 1.0))
    depth = None  # how deep each cell lies in the obstacles: only when a chord is blocked
    chords = n_blocked = n_curv = n_short = 0
    worst_b = worst_k = worst_c = None
    kmax = 0.0
    for vid, wps in paths.items():
        wps = np.asarray(wps, dtype=float).reshape(-1, 2)
        if len(wps) < 2:
            continue
        u, v = area.to_grid(wps[:, 0], wps[:, 1])
        uv = np.stack([u, v], axis=1)
        ok = chords_free(blocked, uv)
        chords += len(ok)
        n_blocked += int((~ok).sum())
        if not ok.all():
            if depth is None:
                from scipy import ndimage

                depth = ndimage.distance_transform_edt(np.pad(~area.free, 1, constant_values=True))
            worst_b = _worse(worst_b, _deepest(area, depth, vid, uv, np.flatnonzero(~ok)), larger=True)
        if vehicle.steering == Steering.CAR:
            bad, k_path, sharpest = _sharpest(vid, wps, reverse.get(vid, ()), vehicle.turn_radius_m)
            n_curv += bad
            kmax = max(kmax, k_path)
            worst_k = _worse(worst_k, sharpest, larger=True)
        if vehicle.clearance_m > 0:
            short, closest = _closest(area, cl, vid, uv, np.flatnonzero(ok), c_cells)
            n_short += short
            worst_c = _worse(worst_c, closest, larger=False)
    und = tuple((vid, int(a), int(b)) for vid, legs in (undrivable or {}).items() for a, b in legs)
    radius = min((recommended_wp_radius_m(vehicle, w) for w in paths.values()), default=0.5)
    return DrivenReport(vehicle, chords, n_blocked, n_curv, n_short, und, worst_b, worst_k, worst_c, radius, kmax)


def _worse(worst: Violation | None, other: Violation | None, *, larger: bool) -> Violation | None:
    """The worse of two violations (the first of equal ones): the larger value, or the smaller."""
    if other is None or (worst is not None and not (other.value > worst.value if larger else
                                                    other.value < worst.value)):
        return worst
    return other


def _deepest(area: Area, depth: np.ndarray, vid: str, uv: np.ndarray, blocked: np.ndarray) -> Violation | None:
    """Of the ``blocked`` chords of a path (grid coordinates ``uv``), the point deepest in an obstacle."""
    worst = None
    for i in blocked:
        t = np.linspace(0, 1, max(2, int(np.ceil(np.hypot(*(uv[i + 1] - uv[i])) * 20)) + 1))
        pu = uv[i, 0] + t * (uv[i + 1, 0] - uv[i, 0])
        pv = uv[i, 1] + t * (uv[i + 1, 1] - uv[i, 1])
        rr = np.clip(np.floor(pv).astype(int), -1, area.height) + 1
        cc = np.clip(np.floor(pu).astype(int), -1, area.width) + 1
        dd = depth[rr, cc]
        j = int(np.argmax(dd))
        val = float(dd[j]) * area.resolution
        if worst is None or val > worst.value:
            x = area.origin[0] + pu[j] * area.resolution
            y = area.origin[1] + (area.height - pv[j]) * area.resolution
            worst = Violation(vid, int(i), float(x), float(y), val)
    return worst


def _sharpest(vid: str, wps: np.ndarray, reverse: tuple[int, ...], turn_radius_m: float
              ) -> tuple[int, float, Violation | None]:
    """A car path's vertices turning sharper than its turn radius allows: how many, the largest
    curvature (1/m), and the sharpest of those too sharp."""
    k = curvature_per_m(wps, reverse)
    if not len(k):
        return 0, 0.0, None
    bad = np.flatnonzero(k > (1.0 + CURVATURE_TOLERANCE) / float(turn_radius_m))
    if not len(bad):
        return 0, float(k.max()), None
    j = int(bad[np.argmax(k[bad])])
    return len(bad), float(k.max()), Violation(vid, j + 1, float(wps[j + 1, 0]), float(wps[j + 1, 1]), float(k[j]))


def _closest(area: Area, cl: Clearance, vid: str, uv: np.ndarray, free: np.ndarray, c_cells: float
             ) -> tuple[int, Violation | None]:
    """Of the ``free`` chords of a path, how many pass closer than ``c_cells`` to an obstacle, and the
    point of least clearance."""
    short, worst = 0, None
    for i in free:
        d, _, near = cl.chord(uv[i], uv[i + 1])
        if d < c_cells * (1 - 1e-6):
            short += 1
        if worst is None or d * area.resolution < worst.value:
            x = area.origin[0] + near[0] * area.resolution
            y = area.origin[1] + (area.height - near[1]) * area.resolution
            worst = Violation(vid, int(i), float(x), float(y), float(d * area.resolution))
    return short, worst


def add_to_summary(text: str, part: str | None, ok: bool) -> str:
    """A check's summary line with one more ``part`` before its verdict, which ``ok`` decides."""
    for tail in ("; plan verified", "; PLAN INVALID"):
        if text.endswith(tail):
            text = text[: -len(tail)]
    if part is not None:
        text += "; " + part
    return text + ("; plan verified" if ok else "; PLAN INVALID")


@dataclass(frozen=True)
class DrivenVerificationReport(VerificationReport):
    """The plan's check with the check of the driven path: ``ok`` needs both."""

    driven: DrivenReport | None = None

    @property
    def ok(self) -> bool:
        return super().ok and (self.driven is None or self.driven.ok)

    def summary(self) -> str:
        return add_to_summary(super().summary(), None if self.driven is None else self.driven.summary(), self.ok)

    def to_json(self) -> dict:
        out = super().to_json()
        if self.driven is not None:
            out["driven"] = self.driven.to_json()
        return out


def with_driven(report: VerificationReport, driven: DrivenReport) -> DrivenVerificationReport:
    """``report`` (coverage and segments) joined with the check of the driven path."""
    base = {f.name: getattr(report, f.name) for f in dataclasses.fields(VerificationReport)}
    return DrivenVerificationReport(**base, driven=driven)


def shaping_reserve_s(vehicle: VehicleModel, n_vehicles: int, stops: int | None = None) -> float:
    """Seconds the planner keeps back from its search for shaping the paths: a car's chain of Dubins
    pieces costs 5 ms of one core a stop where every leg is drivable (Berlin_1_256, 527 stops: 2.8 s),
    about twice that where legs need the retry with more places to change direction (random-64-64-20
    with robot radius 0.3 m); the retries and the repairs after it are cut at the plan's deadline
    (:func:`mtusp.drivestage.drive_within`). A skid path costs next to nothing. ``stops``: the
    routes' stops once the first plan is known (None: before it, a guess)."""
    if vehicle.steering != Steering.CAR:
        return 0.01 * n_vehicles
    if stops is None:
        return 0.5 * n_vehicles
    return 0.1 * n_vehicles + 0.012 * stops
