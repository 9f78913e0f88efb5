"""What a run's MCAP log says about the run, for taking it back after its coordinator crashed or
was restarted (``mtusp run SCENARIO --resume RUN.mcap``; the taking back is :mod:`fleet.takeback`).

:func:`read_resume_point` reads the first run's log, whole or cut short by a SIGKILL (then through
the mcap recovery of :func:`mission_io.mcaplog.recover`: every complete chunk, a second at most
lost), and returns a :class:`ResumePoint`: every plan version logged (``/plan``), where each rover
was (``/fleet/<v>/status`` positions, and the waypoints of its plan it reported reaching: what was
seen is folded again from them, by the coordinator's own rule, with the last ``/seen`` grid the
coordinator logged), which rovers were lost and not
re-admitted (``/events``), where the coordinator listened (the ``link`` event) and the grid it
planned on (``/map/grid``), which must be the scenario's. Bad input is a :class:`fleet.errors.ResumeError`
naming what is wrong: not an MCAP file, a log with no plan, another map.
"""

from __future__ import annotations

import logging
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

from fleet.errors import ResumeError
from mission_io.mcaplog import LogError, check_log, iter_records, recover, topics
from mission_io.mcaplog.layers import SEEN, grid_cells
from mission_io.mcaplog.recover import MAGIC
from mtusp.document import Plan, PlanDocumentError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LoggedPlan:
    """One plan version of the first run, as its log holds it."""

    version: int
    reason: str
    plan: Plan
    time_ns: int


@dataclass(frozen=True)
class ResumePoint:
    """The first run as its log leaves it (see the module doc). ``recovered``: "" for a whole log,
    else what the recovery kept and dropped (the log was cut short)."""

    log_path: str
    plans: tuple[LoggedPlan, ...]
    tracks_m: dict[str, tuple[tuple[float, float], ...]]
    reached_m: tuple[tuple[float, float], ...]
    """The waypoints the rovers reported reaching (seen from, between two position samples)."""
    last_status: dict[str, dict] = field(default_factory=dict)
    lost: tuple[str, ...] = ()
    paused: tuple[str, ...] = ()
    """Rovers the operator paused (``mtusp fleet pause``) and had not resumed when the log ends."""
    listening: tuple[str, ...] = ()
    finished: str = ""
    """The first run's outcome if it logged its end ("" for a run cut short)."""
    grid: dict | None = None
    seen: np.ndarray | None = field(default=None, compare=False, repr=False)
    """The cells the first coordinator counted seen, as its last ``/seen`` grid says (row 0 north; None
    for a log without that layer)."""
    recovered: str = ""
    last_ns: int = 0

    @property
    def latest(self) -> LoggedPlan:
        return self.plans[-1]

    @property
    def first_starts_m(self) -> tuple[tuple[float, float], ...]:
        """Where the rovers of the first plan started (the run's target is what is reachable from them)."""
        return tuple(tuple(map(float, v.waypoints[0])) for v in self.plans[0].plan.vehicles if len(v.waypoints))

    def seen_points_m(self) -> int:
        return sum(len(t) for t in self.tracks_m.values()) + len(self.reached_m)


def read_resume_point(path: str | os.PathLike[str], area=None) -> ResumePoint:
    """The :class:`ResumePoint` of the log at ``path``; with ``area`` (the scenario's map), a log of
    another map is refused. Raises ResumeError naming what is wrong."""
    name = os.fspath(path)
    _check_magic(name)
    try:
        damage = check_log(name)
    except LogError as exc:
        raise ResumeError(f"--resume {name}: {exc}") from None
    if damage is None:
        point = _read(name, name, "")
    else:
        with tempfile.TemporaryDirectory(prefix="mtusp-resume-") as tmp:
            fixed = os.path.join(tmp, "recovered.mcap")
            try:
                res = recover(name, fixed)
            except LogError as exc:
                raise ResumeError(f"--resume {name}: {exc}") from None
            what = (f"cut short ({damage.what}): {res.messages} messages in {res.chunks} chunks recovered, "
                    f"{res.dropped_bytes} bytes after the last whole chunk dropped")
            log.info("%s: %s", name, what)
            point = _read(fixed, name, what)
    if area is not None:
        check_same_map(point, area)
    return point


def _check_magic(name: str) -> None:
    try:
        with open(name, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise ResumeError(f"--resume {name}: cannot open it: {exc.strerror}") from None
    if head != MAGIC:
        raise ResumeError(f"--resume {name}: not an MCAP run log (no MCAP magic at its start)")




def _read(readable: str, name: str, recovered: str) -> ResumePoint:
    """Every record of the log ``readable`` (``name``: the path the user gave) folded into a point."""
    plans: dict[int, LoggedPlan] = {}
    tracks: dict[str, list[tuple[float, float]]] = {}
    reached: dict[tuple[str, int], int] = {}
    last: dict[str, dict] = {}
    lost: set[str] = set()
    paused: set[str] = set()
    listening: tuple[str, ...] = ()
    finished, grid, seen, last_ns = "", None, None, 0
    try:
        for rec in iter_records(readable):
            last_ns = max(last_ns, rec.log_time_ns)
            vt = topics.parse(rec.topic)
            if vt is not None and vt.kind == topics.STATUS:
                st = rec.decoded()
                _take_status(st, vt.vehicle, tracks, reached, last)
            elif rec.topic == topics.PLAN:
                msg = rec.decoded()
                plans[int(msg["version"])] = LoggedPlan(int(msg["version"]), str(msg.get("reason", "")),
                                                        Plan.from_json(msg["plan"]), rec.log_time_ns)
            elif rec.topic == topics.MAP_GRID:
                grid = rec.decoded()
            elif rec.topic == topics.SEEN:
                seen = grid_cells(rec.decoded()) == SEEN
            elif rec.topic == topics.EVENTS:
                ev = rec.decoded()
                kind = ev.get("kind")
                if kind == "lost":
                    lost.add(str(ev.get("vehicle")))
                elif kind == "readmitted":
                    lost.discard(str(ev.get("vehicle")))
                elif kind == "operator" and ev.get("ok"):
                    _take_operator(ev, paused)
                elif kind == "link" and ev.get("listening"):
                    listening = tuple(ev["listening"])
                elif kind == "finished":
                    finished = str(ev.get("outcome", "ended"))
    except (LogError, PlanDocumentError, KeyError, TypeError, ValueError) as exc:
        raise ResumeError(f"--resume {name}: not a run log mtusp can take back: {exc}") from None
    if not plans:
        raise ResumeError(f"--resume {name}: the log holds no plan (the run ended or was killed before its "
                          "first plan): nothing to take back; start the run again without --resume")
    ordered = tuple(plans[v] for v in sorted(plans))
    return ResumePoint(log_path=name, plans=ordered, tracks_m={v: tuple(t) for v, t in tracks.items()},
                       reached_m=_reached_points(ordered, reached), last_status=last, lost=tuple(sorted(lost)),
                       paused=tuple(sorted(paused - lost)),
                       listening=listening, finished=finished, grid=grid, seen=seen, recovered=recovered, last_ns=last_ns)


def _take_status(st: dict, vehicle: str, tracks, reached, last) -> None:
    last[vehicle] = st
    x, y = st.get("x_m"), st.get("y_m")
    if x is not None and y is not None:
        tracks.setdefault(vehicle, []).append((float(x), float(y)))
    version, wp = int(st.get("plan_version", 0)), int(st.get("waypoint_reached", -1))
    if version > 0 and wp >= 0:
        key = (vehicle, version)
        reached[key] = max(reached.get(key, -1), wp)


def _take_operator(ev: dict, paused: set[str]) -> None:
    """An operator's pause or resume (the ``operator`` event) folded into who is paused."""
    vehicles = {str(v) for v in ev.get("vehicles") or ()}
    if ev.get("action") == "pause":
        paused |= vehicles
    elif ev.get("action") == "resume":
        paused -= vehicles


def _reached_points(plans: tuple[LoggedPlan, ...], reached: dict[tuple[str, int], int]):
    """The waypoints each rover reported reaching, of the plan version it then drove."""
    by_version = {p.version: p.plan for p in plans}
    out = []
    for (vehicle, version), upto in sorted(reached.items()):
        plan = by_version.get(version)
        if plan is None or vehicle not in plan.vehicle_ids:
            continue
        wps = plan.vehicle_plan(vehicle).waypoints
        out += [tuple(map(float, p)) for p in wps[: min(upto, len(wps) - 1) + 1]]
    return tuple(out)


def check_same_map(point: ResumePoint, area) -> None:
    """ResumeError unless the log's grid (``/map/grid``) is the scenario's ``area``."""
    g = point.grid
    if g is None:
        raise ResumeError(f"--resume {point.log_path}: the log holds no map grid ({topics.MAP_GRID}): "
                          "it was not written by mtusp run")
    from fleet.reproduce import area_from_record

    logged = area_from_record(g)
    same = (logged.free.shape == area.free.shape and np.isclose(logged.resolution, area.resolution)
            and np.allclose(logged.origin, area.origin) and bool((logged.free == area.free).all()))
    if not same:
        raise ResumeError(f"--resume {point.log_path}: the log is of another map ({g.get('name', '?')}, "
                          f"{logged.width} x {logged.height} cells of {logged.resolution:g} m) than the "
                          f"scenario's ({area.name}, {area.width} x {area.height} cells of {area.resolution:g} m)")
