"""Areas closed and opened during a run (``mtusp fleet close|open``): the coordinator's area is the
scenario's with every closed area burnt in (robot radius + clearance, :mod:`mtusp.keepout`); what
counts for coverage is what stays reachable from where the rovers stand. Reopening gives the cells
back (seen ones stay seen)."""

from __future__ import annotations

import numpy as np

from mtusp.grid import reachable_from_points
from mtusp.keepout import burn_keep_out
from mtusp.zones import KeepOut


class AreaClosures:
    def __init__(self, base_area, margin_m: float) -> None:
        self.base_area = base_area
        self.margin_m = float(margin_m)
        self.first_target: np.ndarray | None = None

    def apply(self, zones, tracker, positions: list[tuple[float, float]]):
        """The area with ``zones`` closed; ``tracker`` (fleet.seen.SeenTracker) retargeted to what is
        reachable in it from ``positions`` (of the first target). Returns the new area."""
        if self.first_target is None:
            self.first_target = tracker.target.copy()
        area = burn_keep_out(self.base_area, KeepOut(tuple(zones)), self.margin_m) if zones else self.base_area
        from fleet.replan import snap_start

        starts = [snap_start(area, x, y) for x, y in positions]
        reach = reachable_from_points(area, starts) if starts else area.free
        tracker.area = area
        tracker.target = self.first_target & area.free & reach
        return area
