"""The live layers of a viewer: a :class:`fleet.livestate.LiveState` (what ``mtusp status`` and the
web page read off Zenoh) turned into the :mod:`fleet.layerfeed` layers, for the live Foxglove server.

:class:`LiveLayers` sends the state as it stands (the map, the cells seen, the routes of the plan in
force, the rovers), then every :class:`~fleet.liverecords.LiveDelta` the state's ticks hand out:
newly seen cells (the ``/seen`` grid at the feed's rate), the rovers that changed (body, pose,
transform; labelled with their state, mode and battery), a new plan's routes, the log lines. The
cells to see are the map's free cells (the viewer does not know which the planner found reachable).
"""

from __future__ import annotations

import threading

import numpy as np

from fleet.layerfeed import LayerFeed
from fleet.liverecords import UNSEEN, LiveDelta, RoverView
from mission_io.mcaplog.layers import RoverPose


class LiveLayers:
    """Feeds ``feed`` from ``state`` (a ``LiveState``) from :meth:`start` until :meth:`stop`."""

    def __init__(self, state, feed: LayerFeed) -> None:
        self.state = state
        self.feed = feed
        self._target = np.array(state.map.free, dtype=bool)
        self._seen = np.zeros_like(self._target)
        self._seq = -1
        self._lock = threading.Lock()
        self._unsubscribe = None

    def start(self) -> None:
        """The state as it stands now, then its deltas."""
        with self._lock:
            self._unsubscribe = self.state.subscribe(self.on_delta)
            snap = self.state.snapshot()
            self._seq = snap.seq
            self.feed.map()
            self._seen = np.asarray(snap.seen_by) != UNSEEN
            self.feed.seen(self._seen, self._target, force=True)
            if snap.routes:
                self.feed.routes(snap.routes, snap.plan_version, radius_m=_radius(snap.rovers))
            for r in snap.rovers:
                self._rover(r)

    def stop(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None

    def on_delta(self, delta: LiveDelta) -> None:
        with self._lock:
            if delta.seq <= self._seq:   # already in the snapshot
                return
            self._seq = delta.seq
            if len(delta.seen_cells):
                self._seen.flat[np.asarray(delta.seen_cells)[:, 0]] = True
            self.feed.seen(self._seen, self._target, force=delta.outcome is not None)
            if delta.plan_changed:
                self.feed.routes(delta.routes, delta.plan_version, radius_m=_radius(delta.rovers))
            for r in delta.rovers:
                self._rover(r)
            for line in delta.log:
                self.feed.log_line(line.kind, line.text, line.time_ns)

    def _rover(self, r: RoverView) -> None:
        if r.x_m is None or r.y_m is None:
            return
        label = f"{r.state.value} {r.mode}".strip()
        if r.battery_pct is not None:
            label += f" {r.battery_pct:.0f}%"
        self.feed.rover(RoverPose(r.vehicle, float(r.x_m), float(r.y_m), r.yaw_deg, self.feed.body_m, label))


def _radius(rovers) -> float | None:
    return max((r.radius_m for r in rovers), default=None)
