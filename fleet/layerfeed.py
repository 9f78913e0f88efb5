"""The fleet's live layers: what the coordinator sees, as Foxglove messages for every sink.

:class:`LayerFeed` turns the planner's map, the seen-so-far tracker, the rovers' statuses, the plan
documents and the events into :mod:`mission_io.mcaplog.layers` messages and hands each to every
sink (anything with ``layer(LayerMessage, t_ns)``: the run log, :class:`fleet.foxlive.FoxgloveLive`).
It keeps the latest message of each latched layer (the map, the seen cells, the routes, each rover's
body), so a viewer that comes late is given the scene as it stands (:meth:`latched`). A sink that
fails is reported through ``logging`` and the run goes on.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Protocol

import numpy as np

from fleet.events import FleetEvent
from fleet.records import VehicleStatus
from mission_io.mcaplog import layers
from mission_io.mcaplog.layers import LayerMessage, RoverPose
from mtusp.area import Area
from mtusp.document import Plan

log = logging.getLogger(__name__)

DEFAULT_BODY_M = 0.6
"""The footprint's side drawn for a rover planned as a point (``robot_radius_m`` 0)."""


class LayerSink(Protocol):
    def layer(self, layer: LayerMessage, t_ns: int | None = None) -> None: ...


class LayerFeed:
    """The live layers of one run, to ``sinks``; thread-safe.

    ``seen_period_s``: the seen-cells grid is sent at most this often (and only when it changed);
    ``bearing_deg``: the compass bearing of the map's x axis (``GeoFrame.bearing_deg``), to turn the
    statuses' compass headings into map-frame yaws.
    """

    def __init__(self, area: Area, sinks: list[LayerSink] | None = None, seen_period_s: float = 1.0,
                 bearing_deg: float = 90.0) -> None:
        self.area = area
        self.bearing_deg = float(bearing_deg)
        self.sinks: list[LayerSink] = list(sinks or [])
        self.seen_period_s = float(seen_period_s)
        self.body_m = DEFAULT_BODY_M
        self._lock = threading.Lock()
        self._latched: dict[tuple[str, str], tuple[LayerMessage, int]] = {}
        self._seen_count = -1
        self._seen_at_ns: int | None = None

    def add_sink(self, sink: LayerSink) -> None:
        """Send to ``sink`` too from now on (a live server started after the feed)."""
        with self._lock:
            self.sinks.append(sink)

    def latched(self) -> list[tuple[LayerMessage, int]]:
        """The scene as it stands: the latest map, seen cells, routes and rover bodies, with their times."""
        with self._lock:
            return list(self._latched.values())

    def map(self, t_ns: int | None = None) -> None:
        """The occupancy grid the fleet plans on."""
        a, t = self.area, _now(t_ns)
        self._send([layers.map_layer(a.free, a.resolution, a.origin, t)], t, latch="map")

    def seen(self, seen: np.ndarray, target: np.ndarray, t_ns: int | None = None, force: bool = False) -> bool:
        """The cells seen so far (``target``: the cells to see); sent when they changed and ``seen_period_s``
        has passed since the last (``force``: whenever they changed). True if sent."""
        t = _now(t_ns)
        count = int(np.count_nonzero(seen))
        with self._lock:
            due = count != self._seen_count and (force or self._seen_at_ns is None
                                                 or t - self._seen_at_ns >= self.seen_period_s * 1e9)
            if due:
                self._seen_count, self._seen_at_ns = count, t
        if due:
            a = self.area
            self._send([layers.seen_layer(seen, target, a.resolution, a.origin, t)], t, latch="seen")
        return due

    def plan(self, plan: Plan, version: int, t_ns: int | None = None) -> None:
        """A plan's routes (replacing the last plan's); its vehicle model sizes the rover bodies."""
        radius = float(plan.vehicle.robot_radius_m)
        self.routes(layers.plan_routes(plan), version, t_ns, layers.plan_views(plan), radius_m=radius)

    def routes(self, routes, version: int | None, t_ns: int | None = None, views=None,
               radius_m: float | None = None) -> None:
        """Each vehicle's route ``(vehicle, [[x, y], ...])`` of plan ``version``, replacing the last plan's;
        ``radius_m`` (the plan's ``robot_radius_m``) sizes the rover bodies from now on."""
        if radius_m is not None:
            self.body_m = 2.0 * radius_m if radius_m > 0 else DEFAULT_BODY_M
        t = _now(t_ns)
        self._send([layers.routes_layer(routes, version, t, views)], t, latch="routes")

    def status(self, st: VehicleStatus, t_ns: int | None = None) -> None:
        """A rover's status: its pose, labelled with its mode, held and battery (nothing until it has a position)."""
        if not st.has_position:
            return
        label = st.mode + (" held" if st.held else "")
        if st.battery_remaining_pct is not None:
            label += f" {st.battery_remaining_pct:.0f}%"
        yaw = layers.map_yaw_deg(st.heading_deg, self.bearing_deg)
        self.rover(RoverPose(st.vehicle, float(st.x_m), float(st.y_m), yaw, self.body_m, label), t_ns)

    def rover(self, pose: RoverPose, t_ns: int | None = None) -> None:
        """A rover's pose: its body, ``/fleet/<v>/pose`` and the ``/tf`` transform."""
        t = _now(t_ns)
        msgs = layers.rover_layers(pose, t)
        self._send(msgs[:1], t, latch=f"rover/{pose.vehicle}")
        self._send(msgs[1:], t)

    def event(self, event: FleetEvent) -> None:
        """An event as a log line."""
        self._send([layers.event_layer(event.kind, event.time_ns, event.payload())], event.time_ns)

    def log_line(self, kind: str, text: str, t_ns: int | None = None, name: str = "fleet") -> None:
        """A line of text as a log line, its level from the event ``kind``."""
        t = _now(t_ns)
        self._send([layers.log_layer(text, layers.event_level(kind), name, t)], t)

    def _send(self, msgs: list[LayerMessage] | tuple[LayerMessage, ...], t: int, latch: str = "") -> None:
        with self._lock:
            if latch:
                self._latched[(msgs[0].topic, latch)] = (msgs[0], t)
            sinks = list(self.sinks)
        for sink in sinks:
            for m in msgs:
                try:
                    sink.layer(m, t)
                except (ValueError, RuntimeError, OSError) as exc:  # a view must never stop the survey
                    log.warning("cannot send %s to %s: %s", m.topic, type(sink).__name__, exc)


def _now(t_ns: int | None) -> int:
    return time.time_ns() if t_ns is None else int(t_ns)

