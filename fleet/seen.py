"""What the fleet has seen so far, from where the rovers have actually been.

Positions come from the rovers' status records (and the waypoints they
report reaching); every new position adds the cells visible from it
(``mtusp.visibility.seen_mask``: within sensor range, free line of sight). The target
is every free cell reachable from the rovers' starts (the planner's rule,
``mtusp.grid.reachable_from_points``); the rest is reported
as unreachable, never silently dropped.
"""

from __future__ import annotations

import logging
import threading

import numpy as np

log = logging.getLogger(__name__)


class SeenTracker:
    """Accumulates the cells seen from driven positions; thread-safe.

    ``add(vehicle, x_m, y_m)`` records a position (cheap, from any thread);
    ``update()`` folds pending positions into ``seen`` with one
    ``mtusp.seen_mask`` call. Positions closer than ``min_step_m`` to the
    vehicle's previous one are skipped.
    """

    def __init__(self, area, sensor_range_m: float, target: np.ndarray, min_step_m: float | None = None) -> None:
        if not sensor_range_m > 0:
            raise ValueError(f"sensor_range_m {sensor_range_m} must be > 0")
        target = np.asarray(target, dtype=bool)
        if target.shape != area.free.shape:
            raise ValueError(f"target shape {target.shape} differs from the map {area.free.shape}")
        self.area = area
        self.sensor_range_m = float(sensor_range_m)
        self.target = target & area.free
        self.min_step_m = float(min_step_m if min_step_m is not None else 0.25 * area.resolution)
        self.seen = np.zeros(area.free.shape, dtype=bool)
        self.tracks: dict[str, list[tuple[float, float]]] = {}
        self._pending: list[tuple[float, float]] = []
        self._lock = threading.Lock()

    def add(self, vehicle: str, x_m: float, y_m: float) -> bool:
        """Record that ``vehicle`` has been at (x_m, y_m); False if skipped."""
        with self._lock:
            track = self.tracks.setdefault(vehicle, [])
            if track:
                px, py = track[-1]
                if (px - x_m) ** 2 + (py - y_m) ** 2 < self.min_step_m ** 2:
                    return False
            track.append((float(x_m), float(y_m)))
            self._pending.append((float(x_m), float(y_m)))
            return True

    def add_seen_from(self, x_m: float, y_m: float) -> None:
        """Count what is visible from (x_m, y_m) without adding it to a track (a waypoint
        a rover reported reaching, between two position samples)."""
        with self._lock:
            self._pending.append((float(x_m), float(y_m)))

    def update(self) -> int:
        """Fold pending positions into ``seen``; returns the number of newly seen target cells."""
        from mtusp.visibility import seen_mask

        with self._lock:
            pending, self._pending = self._pending, []
        if not pending:
            return 0
        pts = np.asarray(pending, dtype=float)
        x0, x1, y0, y1 = self.area.extent
        inside = (pts[:, 0] >= x0) & (pts[:, 0] < x1) & (pts[:, 1] >= y0) & (pts[:, 1] < y1)
        if not inside.all():
            log.warning("%d position(s) outside the map ignored", int((~inside).sum()))
            pts = pts[inside]
        if len(pts) == 0:
            return 0
        todo = self.target & ~self.seen
        if not todo.any():
            return 0
        new = seen_mask(self.area, pts, self.sensor_range_m, targets=todo)
        before = int((self.seen & self.target).sum())
        self.seen |= new
        return int((self.seen & self.target).sum()) - before

    def unseen(self) -> np.ndarray:
        """Target cells not seen yet (bool mask)."""
        return self.target & ~self.seen

    @property
    def coverage(self) -> float:
        total = int(self.target.sum())
        return 1.0 if total == 0 else float((self.seen & self.target).sum()) / total

    def track_arrays(self) -> dict[str, np.ndarray]:
        with self._lock:
            return {v: np.asarray(t, dtype=float).reshape(-1, 2) for v, t in self.tracks.items()}
