"""The live state of a fleet run, for its viewers (the web page, Foxglove): one object fed by the
reader of :mod:`fleet.viewfeed` (the keys ``mtusp status`` reads), read as typed frozen records.

:class:`LiveState` holds the map, the cells seen so far and by which rover (the first to see a
cell owns it; computed here from the rovers' reported positions and the plan's sensor range with
:func:`mtusp.visibility.seen_mask`), each rover's pose, heading, track, remaining route, mode,
battery, progress and state (:class:`RoverState`), the plan version and the event log.

- :meth:`LiveState.snapshot` -> :class:`LiveSnapshot`: everything now (a viewer that joins).
- :meth:`LiveState.tick` -> :class:`LiveDelta` or None: what changed since the last tick (rovers whose
  record changed, newly seen cells, new log lines, a new plan), handed to every subscriber
  (:meth:`LiveState.subscribe`); call it at the viewers' rate (the web server does, at 5 Hz).
  A snapshot's ``seq`` is the last delta it includes, so snapshot + later deltas = the state.

The handlers (``on_status`` ...) are called from Zenoh's threads; everything is under one lock.
The JSON form of the records is :mod:`fleet.livewire`.
"""

from __future__ import annotations

import json
import logging
import math
import threading
from typing import Callable

import numpy as np

from fleet.bus import Subscribers
from fleet.errors import RecordError
from fleet.events import (AssignmentHeld, Finished, FleetEvent, PlanMade, Progress, Replanned, StallCleared,
                          VehicleHeld, VehicleLost, VehicleReadmitted, VehicleReleased, VehicleStalled,
                          event_from_json)
from fleet.liverecords import UNSEEN, LiveDelta, LiveSnapshot, LogLine, MapView, RoverState, RoverView
from fleet.records import VehicleStatus
from fleet.variants import Cause
from mission_io.mcaplog.layers import map_yaw_deg

__all__ = ["LiveState", "plain_line", "RoverState", "MapView", "RoverView", "LogLine", "LiveSnapshot", "LiveDelta",
           "UNSEEN"]

log = logging.getLogger(__name__)

_WAITS = {VehicleHeld: RoverState.HELD, VehicleStalled: RoverState.STALLED}
_ENDS_WAIT = (VehicleReleased, StallCleared, AssignmentHeld)


class LiveState:
    """The fleet now, for viewers; ``area`` a ``mtusp.area.Area`` (the run's map)."""

    def __init__(self, area, describe: Callable[[FleetEvent], str | None] | None = None, bearing_deg: float = 90.0,
                 max_log: int = 500, track_step_m: float | None = None, max_track: int = 4000) -> None:
        free = np.array(area.free, dtype=bool)
        free.setflags(write=False)
        self.area = area
        self.describe = describe or plain_line
        """An event's log line (the CLI's :func:`mtusp.app.eventlines.event_line` in a run); None: not logged."""
        self.bearing_deg = float(bearing_deg)
        """The compass bearing of the map's x axis (``mission_io.geodesy.GeoFrame.bearing_deg``)."""
        self.map = MapView(free, float(area.resolution), tuple(area.origin), str(getattr(area, "name", "") or ""))
        self.max_log = int(max_log)
        self.track_step_m = float(track_step_m if track_step_m is not None else 0.5 * area.resolution)
        self.max_track = int(max_track)
        self._lock = threading.Lock()
        self._seq = 0
        self._subscribers: Subscribers[LiveDelta] = Subscribers()
        self._clear()
        self._reset = False

    def _clear(self) -> None:
        """Everything heard forgotten (the map, the sequence and the subscribers kept)."""
        free = self.map.free
        self._reset = True
        self._vehicles: list[str] = []
        self._status: dict[str, VehicleStatus] = {}
        self._alive: dict[str, bool] = {}
        self._lost: dict[str, str] = {}
        self._waits: dict[str, tuple[RoverState, str]] = {}
        self._tracks: dict[str, list[tuple[float, float]]] = {}
        self._pending: dict[str, list[tuple[float, float]]] = {}
        self._new_track: dict[str, int] = {}
        """Per rover that moved since the last tick, the index of its track's first new point."""
        self._routes: dict[str, np.ndarray] = {}
        self._seen_by = np.full(free.shape, UNSEEN, dtype=np.int16)
        self._sensor_range_m: float | None = None
        self._radius_m = 0.0
        self._plan_version: int | None = None
        self._plan_reason = ""
        self._coverage: float | None = None
        self._outcome: str | None = None
        self._log: list[LogLine] = []
        self._dirty: set[str] = set()
        self._new_log: list[LogLine] = []
        self._new_seen: list[np.ndarray] = []
        self._plan_dirty = False
        self._other_dirty = False

    def reset(self) -> None:
        """Forget everything heard (a replay seeking back): the next tick's delta says ``reset``, and
        a viewer then starts again from a snapshot."""
        with self._lock:
            self._clear()

    # -- in (the handlers of fleet.viewfeed.FleetSink) ------------------------------------------
    def on_status(self, payload) -> None:
        try:
            status = VehicleStatus.from_json(payload) if not isinstance(payload, VehicleStatus) else payload
        except (RecordError, ValueError, TypeError) as exc:
            log.debug("status not understood: %s", exc)
            return
        with self._lock:
            vid = self._known(status.vehicle)
            self._status[vid] = status
            self._dirty.add(vid)
            if status.has_position:
                self._moved(vid, float(status.x_m), float(status.y_m))

    def on_plan(self, payload) -> None:
        try:
            data = json.loads(payload) if not isinstance(payload, dict) else payload
            plan = data["plan"]
            routes = {str(v["id"]): np.asarray(v["waypoints"], dtype=float).reshape(-1, 2) for v in plan["vehicles"]}
            rng = plan.get("sensor_range")
            radius = float((plan.get("vehicle") or {}).get("robot_radius_m") or 0.0)
        except (ValueError, KeyError, TypeError) as exc:
            log.debug("plan not understood: %s", exc)
            return
        with self._lock:
            for vid in routes:
                self._known(vid)
            self._routes = routes
            self._sensor_range_m = math.inf if rng is None else float(rng)
            self._radius_m = radius
            self._plan_version = data.get("version")
            self._plan_reason = str(data.get("reason", ""))
            self._plan_dirty = True
            self._dirty.update(self._vehicles)

    def on_event(self, payload) -> None:
        try:
            ev = payload if isinstance(payload, FleetEvent) else event_from_json(payload)
        except RecordError as exc:
            log.debug("event not understood: %s", exc)
            return
        with self._lock:
            self._take_event(ev)

    def on_alive(self, vehicle: str, present: bool) -> None:
        with self._lock:
            vid = self._known(vehicle)
            self._alive[vid] = present
            if not present:
                self._lost.setdefault(vid, Cause.LIVELINESS.detail)
            elif vid in self._lost and self._lost[vid] == Cause.LIVELINESS.detail:
                del self._lost[vid]
            self._dirty.add(vid)

    def on_roster(self, payload) -> None:
        """The coordinator's roster: rovers heard before this viewer joined, the lost ones."""
        try:
            vehicles = dict(json.loads(payload)["vehicles"])
        except (ValueError, KeyError, TypeError) as exc:
            log.debug("roster not understood: %s", exc)
            return
        for vid, entry in vehicles.items():
            if not isinstance(entry, dict):
                continue
            with self._lock:
                known = vid in self._status
            if isinstance(entry.get("status"), dict) and not known:
                self.on_status(json.dumps(entry["status"]))
            lost = entry.get("lost")
            if isinstance(lost, dict):
                with self._lock:
                    self._lost.setdefault(self._known(vid), str(lost.get("detail") or lost.get("cause") or "lost"))
                    self._dirty.add(vid)

    # -- out ------------------------------------------------------------------------------------
    def subscribe(self, callback: Callable[[LiveDelta], None]) -> Callable[[], None]:
        """``callback(delta)`` at every tick that changed something; returns the unsubscribe."""
        return self._subscribers.subscribe(callback)

    def snapshot(self) -> LiveSnapshot:
        with self._lock:
            self._new_seen.extend(self._fold_seen())   # the next delta carries them to the older viewers
            seen = self._seen_by.copy()
            seen.setflags(write=False)
            return LiveSnapshot(self._seq, self.map, tuple(self._vehicles),
                                tuple(self._rover(v) for v in self._vehicles), seen, self._routes_now(),
                                self._plan_version,
                                self._plan_reason, self._coverage, tuple(self._log), self._outcome)

    def tick(self) -> LiveDelta | None:
        """Fold what came since the last tick into one delta (None: nothing changed) and hand it to
        every subscriber (a subscriber that raises is logged and kept)."""
        with self._lock:
            self._new_seen.extend(self._fold_seen())
            if not (self._reset or self._dirty or self._new_seen or self._new_track or self._new_log
                    or self._plan_dirty or self._other_dirty):
                return None
            self._seq += 1
            cells = np.concatenate(self._new_seen) if self._new_seen else np.zeros((0, 2), dtype=np.int64)
            delta = LiveDelta(self._seq, tuple(self._vehicles), tuple(self._rover(v) for v in self._vehicles
                                                                      if v in self._dirty),
                              cells, tuple((v, i, tuple(self._tracks[v][i:])) for v, i in self._new_track.items()),
                              self._plan_version, self._plan_reason, self._plan_dirty,
                              self._routes_now() if self._plan_dirty else (), self._coverage,
                              tuple(self._new_log), self._outcome, self._reset)
            self._reset = False
            self._dirty, self._new_seen, self._new_log, self._new_track = set(), [], [], {}
            self._plan_dirty = self._other_dirty = False
            subscribers = self._subscribers.now()
        for callback in subscribers:
            try:
                callback(delta)
            except Exception:
                log.exception("a live-state subscriber failed")
        return delta

    # -- inside (under the lock) ----------------------------------------------------------------
    def _known(self, vehicle: str) -> str:
        vid = str(vehicle)
        if vid not in self._vehicles:
            self._vehicles.append(vid)
            self._tracks[vid] = []
            self._pending[vid] = []
        return vid

    def _routes_now(self) -> tuple[tuple[str, tuple[tuple[float, float], ...]], ...]:
        return tuple((v, tuple((float(x), float(y)) for x, y in r)) for v, r in self._routes.items())

    def _moved(self, vid: str, x: float, y: float) -> None:
        track = self._tracks[vid]
        if track and (track[-1][0] - x) ** 2 + (track[-1][1] - y) ** 2 < self.track_step_m ** 2:
            return
        self._new_track.setdefault(vid, len(track))
        track.append((x, y))
        if len(track) > self.max_track:   # thin the older half, keep the shape; viewers get it whole
            del track[:self.max_track // 2:2]
            self._new_track[vid] = 0
        self._pending[vid].append((x, y))

    def _fold_seen(self) -> list[np.ndarray]:
        """The cells newly seen from the positions that came since the last fold, each owned by the
        first rover to see it: a list of (n, 2) arrays of (flat index, owner)."""
        from mtusp.visibility import seen_mask

        if self._sensor_range_m is None:   # no plan yet: the range is not known
            return []
        out = []
        width = self.map.free.shape[1]
        todo = (self._seen_by == UNSEEN) & self.map.free   # once a tick, the cells each rover claims taken off
        for idx, vid in enumerate(self._vehicles):
            pts, self._pending[vid] = self._pending[vid], []
            if not pts or not todo.any():
                continue
            mask = seen_mask(self.area, self._inside(pts), self._sensor_range_m, todo)
            r, c = np.nonzero(mask & todo)
            if len(r):
                self._seen_by[r, c] = idx
                todo[r, c] = False
                out.append(np.stack([r.astype(np.int64) * width + c, np.full(len(r), idx, dtype=np.int64)], axis=1))
        return out

    def _inside(self, pts: list[tuple[float, float]]) -> np.ndarray:
        a = np.asarray(pts, dtype=float)
        x0, y0 = self.map.origin_m
        h, w = self.map.free.shape
        res = self.map.resolution_m
        keep = (a[:, 0] >= x0) & (a[:, 0] < x0 + w * res) & (a[:, 1] >= y0) & (a[:, 1] < y0 + h * res)
        return a[keep]

    def _take_event(self, ev: FleetEvent) -> None:
        text = self.describe(ev)
        if text:
            self._log.append(line := LogLine(ev.time_ns, ev.kind, text.strip()))
            self._new_log.append(line)
            if len(self._log) > self.max_log:
                del self._log[:len(self._log) - self.max_log]
        vid = getattr(ev, "vehicle", None)
        if isinstance(vid, str):
            vid = self._known(vid)
            self._dirty.add(vid)
        if type(ev) in _WAITS and vid:
            self._waits[vid] = (_WAITS[type(ev)], getattr(ev, "blocker", "") or getattr(ev, "detail", ""))
        elif isinstance(ev, _ENDS_WAIT) and vid:
            self._waits.pop(vid, None)
        elif isinstance(ev, VehicleLost):
            self._lost[vid] = f"{ev.cause.value}: {ev.detail}" if ev.detail else ev.cause.value
        elif isinstance(ev, VehicleReadmitted):
            self._lost.pop(vid, None)
        elif isinstance(ev, (Progress, Replanned, PlanMade, Finished)):
            self._other_dirty = True
            if isinstance(ev, (Progress, Finished)):
                self._coverage = float(ev.coverage)
            if isinstance(ev, Finished):
                self._outcome = ev.outcome.value

    def _rover(self, vid: str) -> RoverView:
        s = self._status.get(vid)
        route = self._routes.get(vid)
        reached = s.waypoint_reached if s is not None else -1
        total = 0 if route is None else len(route)
        ahead = () if route is None else tuple((float(x), float(y)) for x, y in route[max(0, reached + 1):])
        state, detail = self._state_of(vid, s)
        return RoverView(vid, self._vehicles.index(vid), state,
                         None if s is None else s.x_m, None if s is None else s.y_m,
                         None if s is None else s.heading_deg, self._yaw(s), "" if s is None else s.mode,
                         False if s is None else s.armed, None if s is None else s.battery_remaining_pct,
                         None if s is None else s.battery_voltage_v, reached, total,
                         0 if s is None else s.plan_version, self._radius_m, tuple(self._tracks[vid]), ahead, detail)

    def _yaw(self, s: VehicleStatus | None) -> float | None:
        return None if s is None else map_yaw_deg(s.heading_deg, self.bearing_deg)

    def _state_of(self, vid: str, s: VehicleStatus | None) -> tuple[RoverState, str]:
        if vid in self._lost:
            return RoverState.LOST, self._lost[vid]
        if vid in self._waits:
            return self._waits[vid]
        if s is not None and s.held:
            return RoverState.HELD, ""
        if s is not None and s.mission_finished:
            return RoverState.DONE, ""
        if s is None or vid not in self._routes or not s.armed:
            return RoverState.WAITING, ""
        return RoverState.DRIVING, ""


def plain_line(ev: FleetEvent) -> str:
    """An event as ``kind field=value ...`` (the log line without a describer)."""
    parts = [f"{k}={getattr(v, 'value', v)}" for k, v in ev.payload().items() if v not in ("", None, [], ())]
    return " ".join([ev.kind, *parts])
