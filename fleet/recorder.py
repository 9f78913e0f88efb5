"""The run recorder: what the coordinator sees and decides, into the MCAP run log.

Statuses (with a ``foxglove.LocationFix`` each), raw MAVLink frames, every plan with the
inputs that reproduce it (``/map/grid`` once, ``/plan/request`` per plan: see
:mod:`fleet.reproduce`), the map and cover once (when a ``GeoFrame`` is given) and every
event on ``/events`` in its JSON form; and the live layers (:mod:`fleet.layerfeed`: the map and
seen cells as ``foxglove.Grid``, rover bodies and routes as ``foxglove.SceneUpdate``, poses, the
``/tf`` transforms, events as ``foxglove.Log``) for the log and any other sink (the live Foxglove
server, :mod:`fleet.foxlive`). The log must never stop a survey: a plan that cannot be logged is
reported through ``logging`` and the run goes on.
"""

from __future__ import annotations

import logging

from fleet import reproduce
from fleet.mapshapes import cover_boxes, map_shapes
from fleet.events import FleetEvent, ParamsChanged
from fleet.layerfeed import LayerFeed
from fleet.records import VehicleStatus
from mtusp.document import Plan

log = logging.getLogger(__name__)

class RunRecorder:
    """Writes one run into ``runlog`` (a ``mission_io.mcaplog.RunLog``); thread-safe as the log is.

    ``frame``: the map's ``GeoFrame``, used only to log the map, cover and routes as WGS84 GeoJSON.
    ``runlog`` None: no log, the live layers only (``layers``, to the sinks added to it).
    """

    def __init__(self, runlog, area, frame=None) -> None:
        self.runlog = runlog
        self.area = area
        self.frame = frame
        self.layers = LayerFeed(area, [runlog] if runlog is not None else [],
                                bearing_deg=frame.bearing_deg if frame is not None else 90.0)

    def status(self, status: VehicleStatus) -> None:
        if self.layers.sinks:   # per status, 5 Hz a rover: the layers only where something takes them
            self.layers.status(status)
        if self.runlog is None:
            return
        self.runlog.status(status.vehicle, status.to_dict())
        if status.latitude_deg is not None:
            self.runlog.fix(status.vehicle, status.latitude_deg, status.longitude_deg, status.altitude_m or 0.0)

    def mavlink(self, vehicle: str, direction: str, raw: bytes, t_ns: int) -> None:
        if self.runlog is not None:
            self.runlog.mavlink(vehicle, direction, raw, t_ns)

    def seen(self, tracker, force: bool = False) -> None:
        """The seen cells of a ``fleet.seen.SeenTracker`` (at most once a second, when they changed)."""
        if self.layers.sinks:
            self.layers.seen(tracker.seen & tracker.target, tracker.target, force=force)

    def plan(self, *, version: int, reason: str, plan: Plan, outcome) -> None:
        """Plan ``version`` (the typed document) and the inputs it was planned from (``outcome``: a
        ``PlanOutcome``)."""
        try:
            if version == 1:
                self.map_and_grid(outcome.cover)
            self.layers.plan(plan, version)
            if self.runlog is None:
                return
            self.runlog.plan_request(reproduce.request_record(version=version, reason=reason, outcome=outcome))
            self.runlog.plan(plan, version, reason, frame=self.frame)
        except (ValueError, RuntimeError) as exc:  # the log must never stop the survey
            log.warning("cannot log plan v%d: %s", version, exc)

    def map_and_grid(self, cover=None) -> None:
        """The map (and ``cover``, None for a given plan's) as GeoJSON when a frame is known, and the grid
        the fleet plans on: once per log, with its first plan (or when a restarted run is taken back)."""
        self.layers.map()
        if self.runlog is None:
            return
        if self.frame is not None:
            self.runlog.map(map_shapes(self.area), cover_boxes(cover, self.area) if cover is not None else None,
                            self.frame)
        self.runlog.grid(reproduce.grid_record(self.area))

    def plan_only(self, *, version: int, reason: str, plan: Plan) -> None:
        """A plan no planner made (a rover's back-off route, :mod:`fleet.livesep`): the document alone."""
        try:
            self.layers.plan(plan, version)
            if self.runlog is None:
                return
            self.runlog.plan(plan, version, reason, frame=self.frame)
        except (ValueError, RuntimeError) as exc:  # the log must never stop the survey
            log.warning("cannot log plan v%d: %s", version, exc)

    def event(self, event: FleetEvent) -> None:
        """An event on ``/events``: the same JSON as on ``mtusp/events``; parameter changes also on
        ``/params``, one message per parameter; a line on ``/log``."""
        self.layers.event(event)
        if self.runlog is None:
            return
        self.runlog.event(event.kind, **event.payload())
        if isinstance(event, ParamsChanged):
            for c in event.changes:
                self.runlog.param_change(event.vehicle, c.name, c.old, c.new)
